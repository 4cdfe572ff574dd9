# eventdc-small with eventdc-tiny's round-3 motion fill (its preset has none yet): does it carry over to
# the wider model? Trained alone, so with both cores.
base: [_protocol.yaml]
name: design-eventdc-small-motion-last
out_dir: runs/design/eventdc-small-motion-last
threads: 2
model: {name: eventdc-small, overrides: {motion_fill: 5}}
