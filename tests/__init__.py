"""rsfix tests: one folder per subpackage of src/rsfix; shared helpers in helpers.py."""
