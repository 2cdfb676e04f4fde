"""The results store (CSV + SQLite) and the columns of a result row."""
