"""Backends: one module per keyword of :data:`cca_opt.pair.registry.BACKENDS`.

Each exposes ``solve(method, encounter, geometry, options) -> Candidate`` for the
methods it implements; :func:`cca_opt.pair.solve` calls it only when the own optima
predict a collision, and checks and costs what it returns.
"""
