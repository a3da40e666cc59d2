"""CLI commands: ncl (registered by :func:`register`)."""


def register(subparsers):
    """Add this module's subcommands to *subparsers* (none yet)."""
