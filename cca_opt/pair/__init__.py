"""cca_opt.pair."""
