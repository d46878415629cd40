"""Tests of the command line (rsfix._cli)."""
