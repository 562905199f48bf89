"""The match file: MCAP schema, writer and reader. Imports nothing from the engine."""
