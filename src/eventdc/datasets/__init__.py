"""Datasets: the eventdc layout (writer, reader, torch Dataset), augmentations and the registry."""

from eventdc.datasets.registry import build_dataset, list_datasets, register_dataset
from eventdc.datasets.layout import DatasetWriter, EventDCLayout, SampleRef, make_meta
from eventdc.datasets.eventdc_dataset import EventDCDataset, to_tensors
from eventdc.datasets.transforms import Augment, crop_sample, hflip_sample
# Loaders of public layouts: importing them registers them (kitti-dc, dsec, mvsec, eventdc-released).
from eventdc.datasets.dsec import DsecDataset
from eventdc.datasets.kitti import KittiDCDataset
from eventdc.datasets.mvsec import MvsecDataset
from eventdc.datasets.released import ReleasedEventDCDataset

__all__ = ["Augment", "DatasetWriter", "DsecDataset", "EventDCDataset", "EventDCLayout", "KittiDCDataset",
           "MvsecDataset", "ReleasedEventDCDataset", "SampleRef", "build_dataset", "crop_sample", "hflip_sample",
           "list_datasets", "make_meta", "register_dataset", "to_tensors"]
