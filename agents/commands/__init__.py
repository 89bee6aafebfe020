"""One module per ``marl`` subcommand; each exposes ``register(subparsers)``."""
