"""The offline command-line tool `toc-ros` over the core."""
