"""The Rerun viewer: what a mission shows, live from the world node or recorded from a sim."""
