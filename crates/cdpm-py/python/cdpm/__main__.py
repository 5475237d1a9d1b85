"""`python -m cdpm ...` runs the `cdpm` command."""

from ._cli import main

if __name__ == "__main__":
    main()
