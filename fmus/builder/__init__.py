"""What builds the FMUs on the user's machine (``pneumaroll build-fmus``, see :mod:`.build`):
never bundled into an FMU."""
