"""Files: atomic writes, design files, results folders, the report of a results folder."""
