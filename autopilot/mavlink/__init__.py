"""Sans-I/O MAVLink: protocol state machines fed with bytes and time, returning bytes."""
