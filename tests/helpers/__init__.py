"""What the tests share, and no test: the one generator of synthetic run files (runs), the other
synthetic datasets (datasets, framework_datasets), oracles, records, figure probes, import probes,
tiny stable-baselines3 runs and the workflow's helpers. Test modules import from here (or take
the fixtures of tests/conftest.py), never from one another (tests/test_architecture.py)."""
