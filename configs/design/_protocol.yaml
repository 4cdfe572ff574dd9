# Design experiments after cpu-bench v2's first run (benchmarks/design.py, docs/benchmark.md "Round 2"):
# the cpu-bench protocol and training data, scored on the val split only.
base: [../cpu-bench/_protocol.yaml]
