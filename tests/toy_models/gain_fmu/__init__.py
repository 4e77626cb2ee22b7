"""A gain y = k·u + b: the smallest model with direct feedthrough, built into an FMU by the tests."""
