"""The thesis's PID cascade: position -> velocity -> attitude -> body rate -> mixer."""
