"""What the three console scripts (coax-sitl, coax-autopilot, coax-sim) share: the entry logic
that turns bad input into one line and exit 2 (``command``)."""
