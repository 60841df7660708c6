"""The commands of ``pkm-xval`` (the top layer): argument parsing, running, the terminal.

Each module is one command (or one workflow's commands); ``compare.cli`` dispatches to
them. Nothing below this layer imports it.
"""
