"""Tests of rsfix.video."""
