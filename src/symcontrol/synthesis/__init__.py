"""symcontrol.synthesis.solve."""
