"""Datasets: the eventdc layout (writer, reader, torch Dataset), augmentations and the registry."""

from eventdc.datasets.registry import build_dataset, list_datasets, register_dataset
from eventdc.datasets.layout import DatasetWriter, EventDCLayout, SampleRef, make_meta
from eventdc.datasets.eventdc_dataset import EventDCDataset, to_tensors
from eventdc.datasets.transforms import Augment, crop_sample, hflip_sample

__all__ = ["Augment", "DatasetWriter", "EventDCDataset", "EventDCLayout", "SampleRef", "build_dataset",
           "crop_sample", "hflip_sample", "list_datasets", "make_meta", "register_dataset", "to_tensors"]
