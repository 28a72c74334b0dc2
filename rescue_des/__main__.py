"""``python -m rescue_des`` runs the CLI.

SIGTERM is taken as Ctrl-C from here on, before the command's imports (most of a second), so
that a ``kill`` while it starts is one line too (``cli`` says so and exits 143)."""

import sys

try:
    import signal

    from rescue_des.errors import raise_terminated

    if hasattr(signal, "SIGTERM") and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
        signal.signal(signal.SIGTERM, raise_terminated)

    from rescue_des.cli import main  # after SIGTERM is taken
except BaseException as stop:  # Ctrl-C or SIGTERM before cli's own guard: one line too
    term = type(stop).__name__ == "Terminated"
    if not (term or isinstance(stop, KeyboardInterrupt)):
        raise
    print(f"{'terminated (SIGTERM)' if term else 'interrupted'} while starting; nothing was done", file=sys.stderr)
    sys.exit(143 if term else 130)

sys.exit(main())
