"""symcontrol.abstraction.model."""
