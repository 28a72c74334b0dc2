"""``python -m rescue_des`` runs the CLI."""

from rescue_des.cli import main

main()
