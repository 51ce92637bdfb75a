"""The MAVLink module (PX4's ``src/modules/mavlink``): the GCS and API links of the vehicle.

Cores (``params``, ``mission_transfer``, ``streams``, ``commands``, ``link``) take decoded
messages and the simulation time and return messages to send; ``udp`` is the socket adapter.
"""
