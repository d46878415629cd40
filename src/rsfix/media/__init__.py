"""Media files: what a path holds (probe), pixel formats and colour, frame sources (a video file, an image
sequence), the encoder's choice, and the atomic writers that keep every other stream of the input."""
