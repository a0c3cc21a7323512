# CLI smoke tests (filled in with the CLI)
