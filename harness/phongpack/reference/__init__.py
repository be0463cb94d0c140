"""The GL-independent half: visibility by ray casting and the float64 oracle."""
