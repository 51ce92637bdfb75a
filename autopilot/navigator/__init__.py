"""PX4's navigator job: the missions and what each mode flies (one mode per module on the
``NavigatorMode`` protocol). No sockets, no clocks."""
