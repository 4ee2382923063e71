"""Everything that becomes a file: names and columns (schema), atomic writes (files), tables,
figures (plots, animate), the report and its check (report, verify)."""
