"""The one base class of the errors whose message is the whole story.

A model raises a :class:`ModelError` (or a subclass) for a bad parameter, a shape that
cannot be found, a step that cannot settle: an FMU reports its message alone, as the
reason of the failure, while any other exception is reported with its type and the line
it came from (it is a defect, not an input the user can change).
"""


class ModelError(Exception):
    """A failure the message explains fully (it names the parameter, input or limit)."""
