"""`python -m comparison.cli` runs the `flume` command."""
from comparison.cli import console_main

console_main()
