"""Kinefit's application layer: command line, web server, worker, storage."""
