"""The 1 kHz control side: the preshaper (paper eq. 15-16, 21), the discrete PD controller, the
tick-by-tick reference follower, and the supervisor with its start, rejoin, hold and safe-stop decisions."""
