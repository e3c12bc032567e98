"""The wire and the buses: keys, codec, wire messages, fault injection, memory and Zenoh buses."""
