"""Tests of rsfix.image."""
