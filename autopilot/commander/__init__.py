"""PX4's commander job: arming, the mode the vehicle is in, failsafes (as mode switches), the
land detector. No sockets, no clocks: times are sim seconds, passed in."""
