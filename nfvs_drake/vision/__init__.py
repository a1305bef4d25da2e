"""Images: the target board as visual geometry, RgbdSensor set-up (pixel convention) and
the marker detector that turns a rendered frame into pixel features."""
