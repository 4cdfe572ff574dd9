# cpu-bench: ablation of eventdc-tiny: the paper's head at 1/4 resolution, upsampled bilinearly (v1's tiny),
# instead of the residual head. eventdc train --config configs/cpu-bench/eventdc-tiny-paper-head.yaml
base: [eventdc-tiny.yaml]  # its data and loss; the model differs
name: cpu-bench-eventdc-tiny-paper-head
out_dir: runs/cpu-bench/eventdc-tiny-paper-head
model: {name: eventdc-tiny, overrides: {head: paper, full_resolution_head: false, head_blocks: 0, motion_fill: 0, deskew_max_px: 0,
                                    guide_rays: false, guide_event_time: false}}
