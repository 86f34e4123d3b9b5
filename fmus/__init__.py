"""pythonfmu slave definitions of the three FMUs and their build (see :mod:`.build`)."""
