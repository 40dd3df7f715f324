"""State estimation: the filter that turns sensor samples into the controllers' state."""
