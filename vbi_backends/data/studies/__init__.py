"""Built-in study definitions (TOML); ``demo.toml`` is what ``vbi study`` runs without a file."""
