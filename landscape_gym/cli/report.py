"""``landscape-gym-report RUN_DIR [-o OUT] [--no-gif]``: a run's offline HTML page (:mod:`landscape_gym.runs.report`).

One line on stderr naming the path and exit code 1 on an error, no traceback (``HYDRA_FULL_ERROR=1``: the traceback).
"""

from __future__ import annotations

from collections.abc import Sequence

from landscape_gym.cli.console import OneLineParser, fail
from landscape_gym.runs.report import REPORT_NAME, write_report

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """``landscape-gym-report RUN_DIR [-o OUT] [--no-gif]``: write the report, print its path, return 0.

    A folder that is not a run, or a file that cannot be written, is one line on stderr naming the path and exit code
    1 (``HYDRA_FULL_ERROR=1``: the traceback, as the other commands).
    """
    parser = OneLineParser(prog="landscape-gym-report", description=(
        "Write one self-contained HTML page (no server, no internet) of a landscape-gym run, a drop-in callback "
        "run, a CMA-ES run, or a multirun sweep side by side."))
    parser.add_argument("run_dir", help="a run folder, or a folder of runs (a multirun sweep)")
    parser.add_argument("-o", "--out", default=None, help=f"output file (default RUN_DIR/{REPORT_NAME})")
    parser.add_argument("--no-gif", dest="gif", action="store_false",
                        help="leave out the GIF downloads of the slices (a smaller page)")
    args = parser.parse_args(argv)
    try:
        target = write_report(args.run_dir, args.out, gif=args.gif)
    except (OSError, ValueError) as err:
        fail("landscape-gym-report", err)
    print(target)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
