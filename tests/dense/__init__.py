"""Tests of rsfix.dense."""
