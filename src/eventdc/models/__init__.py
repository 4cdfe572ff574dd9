"""Models. Until the learned models land, the non-learned baselines live in ``baselines``."""
