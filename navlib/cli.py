"""Command-line helpers shared by the processes' parsers."""
from __future__ import annotations

import re

# A comma-separated list of numbers whose first one is negative ("-33.87,151.21"): argparse
# takes it for an option unless it is written OPTION=VALUE.
_NEGATIVE_LIST = re.compile(r"^-\d*\.?\d+(?:[eE][-+]?\d+)?(?:,[-+]?\d*\.?\d+(?:[eE][-+]?\d+)?)+$")


def attach_negative_lists(argv: list[str], options: tuple[str, ...]) -> list[str]:
    """``argv`` with ``OPTION VALUE`` written ``OPTION=VALUE`` where VALUE is a list of numbers
    that starts with a minus sign, for the given options (e.g. ``--home -33.87,151.21``, a
    southern latitude, or ``--initial -120,40,90,1``), so that argparse does not read the value
    as an option.

    Parameters
    ----------
    argv : list of str
        Arguments, without the program name.
    options : tuple of str
        Options that take one comma-separated list of numbers.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        arg = argv[i]
        if arg in options and i + 1 < len(argv) and _NEGATIVE_LIST.match(argv[i + 1]):
            out.append(f"{arg}={argv[i + 1]}")
            i += 2
            continue
        out.append(arg)
        i += 1
    return out
