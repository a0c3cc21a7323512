# Benchmarks (filled in later)
