"""Tests of rsfix.rs."""
