format: eventdc-weights-index
version: 1
weights: {}
