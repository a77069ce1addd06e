"""The ``vislandmark`` command line: one module per command."""

from ._main import InputError, build_parser, main, read_image, recognition_json  # noqa: F401
