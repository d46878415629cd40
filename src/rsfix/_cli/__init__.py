"""Command-line interface (calls the library; nothing in the library imports it)."""
