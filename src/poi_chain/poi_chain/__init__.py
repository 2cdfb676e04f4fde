"""poi_chain package."""
