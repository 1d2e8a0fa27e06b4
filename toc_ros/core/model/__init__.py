"""The arm and the path it follows: kinematics and dynamics of the five-bar (paper eq. 1-3), the tip path
as a spline in arc length, and the friction lines of eq. 19-20."""
