"""A first-order lag: the smallest model of the ``modelkit.model`` protocol, built into an FMU by the tests."""
