"""Tests of rsfix.sim."""
