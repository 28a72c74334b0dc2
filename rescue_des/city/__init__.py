"""The city: map model, paths, partitions, routing, and its sources (generated, legacy, GML)."""
