"""`python -m cdpm ...` runs the `cdpm` command."""

from ._cli import main

main()
