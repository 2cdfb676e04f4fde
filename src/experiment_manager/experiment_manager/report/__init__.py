"""The report (markdown + figures) of one or more results directories, and the thesis CSV format."""
