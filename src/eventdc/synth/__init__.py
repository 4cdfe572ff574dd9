"""Scene generation: the dynamic-scene data engine (docs/synth.md) and ``toy``, the minimal scene of
``eventdc demo``."""

from eventdc.synth.config import PRESETS, SynthConfig, make_config
from eventdc.synth.dataset import generate_dataset, merge_datasets
from eventdc.synth.engine import Sample, SequenceEngine

__all__ = ["PRESETS", "Sample", "SequenceEngine", "SynthConfig", "generate_dataset", "make_config", "merge_datasets"]
