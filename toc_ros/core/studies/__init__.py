"""Studies on top of the chain: friction identification (paper §5), open-loop comparisons of the plant
levels, and gain tuning."""
