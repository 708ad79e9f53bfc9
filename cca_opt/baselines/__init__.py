"""cca_opt.baselines."""
