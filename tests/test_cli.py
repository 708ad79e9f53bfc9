"""The cca-opt command line: backends and solve (simulate, report and bench have their own tests)."""

import json

from cca_opt.cli import main


def test_backends_lists_every_method(capsys):
    assert main(["backends"]) == 0
    out = capsys.readouterr().out
    for word in ("fcca:", "dcca:", "scca:", "clarabel", "ipopt", "analytic", "installed"):
        assert word in out


def test_backends_options_lists_every_option_with_its_default(capsys):
    from cca_opt import registry

    assert main(["backends", "--options"]) == 0
    out = capsys.readouterr().out
    for method in registry.METHODS:
        for backend in registry.AUTO_ORDER[method]:
            for name, opt in registry.options_of(method, backend).items():
                assert f"{name:<13} default {opt.default!r:<8} {opt.doc}" in out


def test_solve_prints_a_verified_solution(capsys):
    assert (
        main(["solve", "--method", "dcca", "--backend", "clarabel", "--options", '{"relative": "nearest"}'])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "dcca" and out["side"] == "right" and out["residuals"]["max"] <= 1e-6


def test_errors_exit_with_2_and_a_message(capsys):
    assert main(["solve", "--backend", "gurobi"]) == 2
    assert "unknown backend 'gurobi'" in capsys.readouterr().err
    assert main(["solve", "--backend", "grid", "--options", '{"resolution": 0}']) == 2
    assert "resolution" in capsys.readouterr().err
