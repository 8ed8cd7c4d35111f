"""RL Zoo hyperparameters of GR2PO (data only), shipped as ``zoo_plugins.hyperparams``."""
