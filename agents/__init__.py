"""The AUV's mind: planner, consensus, hunting. Pure, no I/O.

Every component is a state machine or a pure function: it is handed `now`,
observations and received messages, and returns commands and messages to
send. Nothing here sleeps, reads a clock or touches a socket.
"""
