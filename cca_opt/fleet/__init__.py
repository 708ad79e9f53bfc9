"""cca_opt.fleet.robots."""
