"""Control and plant joined: the offline closed loop, its per-run result, the recorder that builds
the result from per-tick records, the metrics, and period timing."""
