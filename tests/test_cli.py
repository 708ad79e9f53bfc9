"""The cca-opt command line: every bad argument is one line and exit status 2, before any work."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from cca_opt.cli import angle, main

BAD = [
    (["solve", "--p-a=abc"], "--p-a"),
    (["solve", "--options", "{resolution: 8}"], "--options"),
    (["solve", "--options", "[1,2]"], "--options"),
    (["solve", "--r-a=pie"], "--r-a"),
    (["solve", "--r-a", "3pi/0"], "--r-a"),
    (["solve", "--r-a", "0/0"], "--r-a"),
    (["solve", "--r-b", "pi/0"], "--r-b"),
    (["solve", "--r-b=-pi/0.0"], "--r-b"),
    (["solve", "--v-max-a", "0"], "--v-max-a"),
    (["solve", "--radius-b", "-1"], "--radius-b"),
    (["solve", "--v-b=-1.5,0"], "v_b"),
    (["solve", "--options", '{"tie_tol": 2}'], "tie_tol"),
    (["solve", "--encounter", "/nonexistent/e.json"], "--encounter"),
    (["solve", "--backend", "gurobi"], "gurobi"),
    (["solve", "--method", "xcca"], "--method"),
    (["simulate", "--options", "nope"], "--options"),
    (["simulate", "--risk", "1"], "--risk"),
    (["simulate", "--risk", "-0.1"], "--risk"),
    (["simulate", "--estimator", "ekf"], "--estimator"),
    (["crowd", "--risk", "2"], "--risk"),
    (["crowd", "--n", "4", "--risk", "0.6"], "--risk: risk must be a probability in [0, 0.5)"),
    (["crowd", "--n", "4", "--risk", "0.5"], "--risk: risk must be a probability in [0, 0.5)"),
    (["simulate", "--risk", "0.7"], "--risk: risk must be a probability in [0, 0.5)"),
    (["simulate", "--risk", "nan"], "--risk"),
    (["crowd", "--estimator", "particle"], "--estimator"),
    (["perception", "--json", "out.txt"], "--json"),
    (["perception", "--workers", "0"], "--workers"),
    (["simulate", "--plot", "/nonexistent/x.png"], "--plot"),
    (["simulate", "--plot", "/proc/x.png"], "--plot: cannot write to folder '/proc'"),
    (["crowd", "--scenario", "circel", "--n", "8"], "unknown fleet scenario 'circel'"),
    (["simulate", "--save", "/nonexistent/x.json"], "--save"),
    (["simulate", "--save", "x.csv"], "--save"),
    (["simulate", "--plot", "x.svg"], "--plot"),
    (["simulate", "--scenario", "crossing:nan"], "the crossing angle must be in (0, 180] degrees, got nan"),
    (["simulate", "--scenario", "square"], "scenario"),
    (["simulate", "--hysteresis", "2"], "--hysteresis"),
    (["simulate", "--seed", "-1"], "--seed"),
    (["report", "--out", "/proc/x"], "--out"),
    (["report", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
    (["report", "--scheduler", "nowhere"], "--scheduler"),
    (["report", "--workers", "0"], "--workers"),
    (["bench", "--encounters", "0"], "--encounters"),
    (["bench", "--repeats", "-1"], "--repeats"),
    (["bench", "--json", "out.txt"], "--json"),
    (["validate", "everything"], "part"),
    (["nonsense"], "command"),
]


@pytest.mark.parametrize("argv,field", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_every_bad_argument_is_one_line_and_exit_status_2(argv, field, capsys):
    start = time.perf_counter()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("cca-opt: error: ") and err.count("\n") == 1 and field in err, err
    assert "Traceback" not in err and time.perf_counter() - start < 5  # before any long work


def test_the_console_script_exits_2_without_a_traceback():
    res = subprocess.run([sys.executable, "-m", "cca_opt", "solve", "--p-a=abc"], capture_output=True, text=True)
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "--p-a" in res.stderr and not res.stdout


def test_version_and_python_m(capsys):
    import cca_opt

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.strip() == f"cca-opt {cca_opt.__version__}"
    res = subprocess.run([sys.executable, "-m", "cca_opt", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "solve" in res.stdout and "``" not in res.stdout


def test_a_missing_extra_is_named_with_its_pip_line(monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "matplotlib" else real(name, *a))
    assert main(["simulate", "--plot", "x.png"]) == 2
    assert "pip install 'cca_opt[report]'" in capsys.readouterr().err
    assert main(["report", "--out", "somewhere"]) == 2
    err = capsys.readouterr().err
    assert "matplotlib" in err and "pip install 'cca_opt[report]'" in err


@pytest.mark.parametrize(
    "text,value", [("1.5", 1.5), ("pi", np.pi), ("-pi/2", -np.pi / 2), ("3pi/4", 0.75 * np.pi),
                   ("0.5*pi", 0.5 * np.pi), ("-2", -2.0), ("1e-3", 1e-3)]
)  # fmt: skip
def test_angles(text, value):
    assert angle(text) == pytest.approx(value)


@pytest.mark.parametrize("text", ["3pi/0", "0/0", "pi/0", "-pi/0.0", "1/00"])
def test_an_angle_over_zero_is_refused_naming_the_denominator(text):
    import argparse

    with pytest.raises(argparse.ArgumentTypeError, match="denominator"):
        angle(text)


def test_backends_lists_every_method(capsys):
    assert main(["backends"]) == 0
    out = capsys.readouterr().out
    for word in ("fcca:", "dcca:", "scca:", "clarabel", "dual", "ipopt", "analytic", "installed"):
        assert word in out


def test_backends_options_lists_every_option_with_its_default_and_values(capsys):
    from cca_opt.baselines.orca import ORCA_OPTIONS
    from cca_opt.pair import registry

    assert main(["backends", "--options"]) == 0
    listed, method, backend = {}, None, None
    for line in capsys.readouterr().out.splitlines():
        if not line.startswith(" "):
            method, backend = line.split()[0].rstrip(":"), None
        elif not line.startswith("      "):
            backend = line.split()[0]
        else:
            listed.setdefault((method, backend), {})[line.split()[0]] = line
    for m in registry.METHODS:
        for backend in registry.AUTO_ORDER[m]:
            opts = registry.options_of(m, backend)
            assert set(listed[m, backend]) == set(opts)
            for name, opt in opts.items():
                line = listed[m, backend][name]
                assert repr(opt.default) in line and opt.allowed in line and opt.doc in line
    assert "'paper' or 'nearest'" in listed["dcca", "grid"]["relative"]
    assert set(listed["orca", None]) == set(ORCA_OPTIONS)


def _standard_json(text):
    """``text`` read as standard JSON: ``Infinity`` and ``NaN``, which Python's json alone accepts, refused."""

    def refuse(name):
        raise ValueError(f"not standard JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_solve_prints_a_verified_solution(capsys, tmp_path):
    assert main(["solve", "--method", "dcca", "--backend", "clarabel", "--options", '{"relative": "nearest"}']) == 0
    out = _standard_json(capsys.readouterr().out)
    assert out["horizon"] == "inf"  # the paper's cone: an infinite horizon, as a text that reads back as float
    assert out["method"] == "dcca" and out["side"] == "right" and out["residuals"]["max"] <= 1e-6
    assert main(["solve", "--r-b=pi/2", "--p-b=0,-5", "--v-b=0,1", "--v-max-b", "2", "--radius-a", "0.5"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal" and out["residuals"]["max"] <= 1e-6
    enc = tmp_path / "e.json"
    enc.write_text(json.dumps({"p_b": [3, 0], "v_max_b": 1e-6, "v_b": [0, 0], "r_b": 0.0}))
    assert main(["solve", "--encounter", str(enc)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert np.hypot(*out["v_b"]) <= 1e-6 * (1 + 1e-6)
    enc.write_text(json.dumps({"p_c": [3, 0]}))
    assert main(["solve", "--encounter", str(enc)]) == 2
    assert "p_c" in capsys.readouterr().err


def test_plot_prints_the_path_it_wrote(tmp_path, capsys):
    png = tmp_path / "y.png"
    assert main(["simulate", "--scenario", "aslant", "--method", "scca", "--plot", str(png)]) == 0
    assert f"plot: {png}" in capsys.readouterr().out and png.stat().st_size > 5000


@pytest.mark.parametrize("argv,field", [
    (["crowd", "--n", "100000", "--scenario", "circle"], "of memory"),
    (["crowd", "--scenario", "orthogonal", "--n", "5"], "n must be 2"),
    (["crowd", "--scenario", "crossing", "--n", "3"], "multiple of 2"),
    (["crowd", "--scenario", "doorway", "--n", "1"], "multiple of 2"),
    (["crowd", "--scenario", "blocks", "--n", "5"], "multiple of 4"),
    (["crowd", "--scenario", "blocks", "--n", "104"], "at most 100"),
    (["crowd", "--options", '{"time_step": 1e9}'], "--dt"),
    (["crowd", "--options", '{"max_neighbours": 3}'], "--max-neighbours"),
    (["crowd", "--dt", "0"], "--dt"),
    (["crowd", "--max-neighbours", "-1"], "--max-neighbours"),
    (["simulate", "--scenario", "crossing:720"], "(0, 180]"),
    (["simulate", "--scenario", "crossing:0"], "(0, 180]"),
])  # fmt: skip
def test_bad_crowd_and_simulate_arguments_end_in_one_line_before_any_work(argv, field, capsys):
    import time

    from cca_opt.cli import main

    start = time.perf_counter()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cca-opt: error:") and field in err
    assert time.perf_counter() - start < 5.0  # refused before the run, not after it


def test_the_decisions_options_are_listed(capsys):
    from cca_opt.cli import build_parser, main

    assert main(["backends", "--options"]) == 0
    out = capsys.readouterr().out
    for name in ("right_of_way", "time_step", "max_neighbours", "clearance", "reaction_radius"):
        assert name in out
    helptext = build_parser()._subparsers._group_actions[0].choices["crowd"].format_help()
    assert "right_of_way" in helptext and "clearance" in helptext


@pytest.mark.parametrize("n", ["100000000", "10000000", "3000"])
def test_a_crowd_too_large_is_refused_before_its_scenario_is_built(n):
    """In a fresh process: refused in one line within seconds, its peak memory that of the imports alone.

    3000 robots on the circle run 76801 steps: 29 GiB, or hours where that fits.
    """
    code = ("import sys; from cca_opt.cli import main; rc = main(['crowd', '--n', sys.argv[1]]); "
            "peak = [line for line in open('/proc/self/status') if line.startswith('VmHWM')][0].split()[1]; "
            "print(rc, peak)")  # fmt: skip
    start = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", code, n], capture_output=True, text=True, timeout=60)
    elapsed = time.perf_counter() - start
    rc, peak_kib = map(int, res.stdout.split())
    assert rc == 2 and res.stderr.count("\n") == 1 and res.stderr.startswith("cca-opt: error: the circle scenario")
    assert "of memory" in res.stderr or "would take at least" in res.stderr, res.stderr
    assert elapsed < 10 and peak_kib < 200 * 1024, (elapsed, peak_kib)  # no array of the scenario was built


def test_conflicting_crowd_options_are_refused_in_one_line(tmp_path, capsys):
    path = tmp_path / "five.json"
    th = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    start = (8 * np.stack([np.cos(th), np.sin(th)], 1)).tolist()
    path.write_text(json.dumps({"fleet": {"positions": start, "velocities": [[0, 0]] * 5,
                                          "goals": (-np.asarray(start)).tolist()}}))  # fmt: skip
    for argv, field in [(["crowd", "--scenario", str(path), "--n", "10"], "--n"),
                        (["crowd", "--n", "4", "--noise", "0.05", "--sigma", "0.1"], "--noise and --sigma"),
                        (["crowd", "--n", "4", "--dt", "1e6"], "--dt must be at most 3 s"),
                        (["crowd", "--n", "4", "--dt", "4", "--neighbour-dist", "100"], "--dt must be at most 3 s"),
                        (["crowd", "--scenario", "robotarium", "--n", "4", "--dt", "1"], "at most 0.85 s")]:
        start_t = time.perf_counter()
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("cca-opt: error: ") and err.count("\n") == 1 and field in err, (argv, err)
        assert time.perf_counter() - start_t < 5
    assert main(["crowd", "--scenario", str(path), "--no-progress"]) == 0  # the file's own five robots
    assert "robots                   5" in capsys.readouterr().out


def test_the_crowd_prints_the_noise_model_it_ran(capsys):
    assert main(["crowd", "--n", "2", "--sigma", "1e9", "--no-progress"]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "sigma 1e+09 m" in head and "noise" not in head, head
    assert main(["crowd", "--n", "2", "--noise", "0.01", "--no-progress"]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert "noise 0.01" in head and "sigma" not in head, head
    assert main(["crowd", "--n", "2", "--dt", "0.5", "--no-progress"]) == 0
    assert "steps                    " in capsys.readouterr().out


def test_a_closed_output_pipe_ends_quietly():
    """``cca-opt ... | head``: when the reader goes away, the command stops with 141 (as a filter killed by
    SIGPIPE does) and no traceback."""
    import os

    read, write = os.pipe()
    os.close(read)  # the reader is gone before the first line
    try:
        p = subprocess.run([sys.executable, "-m", "cca_opt", "backends", "--options"], stdout=write,
                           stderr=subprocess.PIPE, text=True, timeout=120)  # fmt: skip
    finally:
        os.close(write)
    assert p.returncode == 141 and "Traceback" not in p.stderr, p.stderr


def test_a_scenario_file_that_is_not_utf8_text_is_one_line_and_exit_status_2(tmp_path, capsys):
    bad = tmp_path / "s.json"
    bad.write_bytes(b"\xff\xfe{}")
    for argv in (["crowd", "--scenario", str(bad)], ["solve", "--encounter", str(bad)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("cca-opt: error: ") and err.count("\n") == 1 and "not UTF-8" in err, err
