"""Recording sinks that watch the event bus: Rerun (.rrd) and MCAP (.mcap)."""
