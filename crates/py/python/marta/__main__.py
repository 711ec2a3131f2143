"""``python -m marta …`` is the ``marta`` command line (the same Rust program)."""

import sys

from . import _core


def main() -> None:
    """Runs the command line on ``sys.argv`` and exits with its code."""
    sys.exit(_core.cli(["marta", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
