"""CLI subcommands; each module exposes register(subparsers)."""


def cli_warnings(command: str = "") -> None:
    """How the command line shows depthfill's InputWarnings: one line each, "depthfill COMMAND: warning: ...",
    on stderr (Python's default prints the source line too). The API's depth-range warning is left to the
    commands' own, which name the flag that fixes it (--depth-scale, --depth-encoding). Call it in the main
    process and in every worker process."""
    import sys
    import warnings

    from ..errors import InputWarning

    previous = warnings.showwarning
    if getattr(previous, "depthfill_cli", False):  # installed already (main() called again in this process)
        previous.shown.clear()  # a new run: its warnings are said again
        return

    shown: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, InputWarning):
            if str(message) not in shown:  # a message once per run, wherever it is raised from
                shown.add(str(message))
                print(f"depthfill{' ' + command if command else ''}: warning: {message}", file=sys.stderr)
        else:
            previous(message, category, filename, lineno, file, line)

    show.depthfill_cli, show.shown = True, shown  # type: ignore[attr-defined]
    warnings.showwarning = show
    warnings.filterwarnings("always", category=InputWarning)  # show() says each message once
    warnings.filterwarnings("ignore", message="raw_depth's median observed depth", category=InputWarning)
