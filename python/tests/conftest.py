"""Shared settings of the hfc_swarm tests: small configs so the suite runs in seconds."""

# The planning task's scenario pool from 4 hunts instead of train.hunts = 200.
PLAN_KW = {"train_hunts": 4}
