"""Data files shipped with vbi_backends (built-in studies)."""
