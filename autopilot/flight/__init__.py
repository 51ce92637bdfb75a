"""The flight core, estimate -> control -> setpoints: the estimator (``estimator/``, and
``state_estimate`` turning its output into the controller's state), the controller
(``control/``), the reference trajectories (``trajectories/``) and the plan of them that gives
the setpoint at each step (``setpoints``); ``stack.FlightStack`` composes them and runs at the
controller rate. No sockets, no clocks."""
