"""The ``rescue-des`` console script (and ``python -m rescue_des``): the command, guarded from its first line.

SIGTERM is taken as Ctrl-C before the command's imports (most of a second: pydantic, numpy,
typer), so that a ``kill`` or a Ctrl-C while it starts is one line too (exit 143 or 130). A
bare ``--version`` is answered without those imports.
"""

import sys


def main() -> int:
    try:
        import signal

        from rescue_des.errors import raise_terminated

        if hasattr(signal, "SIGTERM") and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
            signal.signal(signal.SIGTERM, raise_terminated)
        if sys.argv[1:] == ["--version"]:
            from rescue_des import __version__

            try:
                print(f"rescue-des {__version__}", flush=True)
            except BrokenPipeError:  # stdout closed (``| head``): quiet, as cli.main is for any command
                import os

                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                return 141
            return 0
        from rescue_des.cli import main as command  # after SIGTERM is taken
    except BaseException as stop:  # Ctrl-C or SIGTERM before cli's own guard: one line too
        term = type(stop).__name__ == "Terminated"
        if not (term or isinstance(stop, KeyboardInterrupt)):
            raise
        print(f"{'terminated (SIGTERM)' if term else 'interrupted'} while starting; nothing was done", file=sys.stderr)
        return 143 if term else 130
    return command()
