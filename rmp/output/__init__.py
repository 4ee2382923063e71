"""Everything that becomes a file: names, columns and atomic writes (files), tables, figures
(plots, animate), the report and its check (report, verify)."""
