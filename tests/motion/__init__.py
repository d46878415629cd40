"""Tests of rsfix.motion."""
