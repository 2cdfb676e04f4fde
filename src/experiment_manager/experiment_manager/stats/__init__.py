"""Summaries of results per setting, agreement with the thesis, Byzantine comparisons."""
