# Round 5's preset (eventdc-tiny-deskew-rays) trained again, same seeds, on the code of rounds 6 to 12
# (2026-12-23: the latency rewrites of f9583da and the numba DCN's larger tiles compute the same function
# to float rounding, which sends a training on another path). The runs were trained under the preset's
# own name on 2026-12-23 22:30-22:56 UTC and renamed to this config's folder.
base: [eventdc-tiny-deskew-rays.yaml]
name: design-eventdc-tiny-deskew-rays-rerun
out_dir: runs/design/eventdc-tiny-deskew-rays-rerun
