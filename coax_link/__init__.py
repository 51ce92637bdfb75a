"""PX4's simulator link, as both processes speak it (docs/protocol.md): the message encodings
and quantisation of the lockstep step (``wire``) and a fixed-layout codec for the per-step
messages, byte-identical to pymavlink's (``fastcodec``)."""
