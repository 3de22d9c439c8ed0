"""Paper VI (model predictive variable impedance) experiments: one module per experiment."""
