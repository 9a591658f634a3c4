"""Infrastructure every layer shares: numbers, statuses and errors, the compiled kernels' decorators and cache, records, registries, validation, progress and the machine's resources."""
