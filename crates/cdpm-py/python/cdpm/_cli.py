"""The `cdpm` command installed with the Python package: the Rust CLI, run in-process.

Same flags, output and exit codes as the `cdpm` binary built by `cargo install --path
crates/cdpm-cli`.
"""

import sys

from ._cdpm import _cli_main


def main() -> None:
    # "cdpm" as the program name whether run as the console script or `python -m cdpm`.
    sys.exit(_cli_main(["cdpm", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
