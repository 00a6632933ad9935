"""Node-group builders (world sky, later materials); per-frame values are written by addon.rig, never by drivers."""
