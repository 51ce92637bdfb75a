"""The autopilot process: its command line (``cli``), the composition root that builds the
vehicle from an airframe and its parameters (``compose``), the simulator-link adapter
(``hil_client``) and the JIT warm-up before it connects (``warmup``)."""
