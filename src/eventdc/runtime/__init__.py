"""The runtime layer: what ``train``, ``eval``, ``infer``, ``export``, ``bench`` and ``demo`` share.

- :mod:`~eventdc.runtime.device`: the device to run on, moving batches there, thread counts, latency.
- :mod:`~eventdc.runtime.data`: datasets from a ``data`` config section, and their loaders.
- :mod:`~eventdc.runtime.batch`: model inputs from samples or arrays, checks, padded prediction.
- :mod:`~eventdc.runtime.scoring`: a model (or a non-learned method) scored over a dataset split.
- :mod:`~eventdc.runtime.onnx`: a model traced to ONNX, and onnxruntime sessions.
- :mod:`~eventdc.runtime.rng`: seeding, and saving/restoring every random generator.

The command modules sit on these and never import one another (docs/architecture.md).
"""
