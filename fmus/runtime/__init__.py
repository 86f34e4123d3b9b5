"""What runs inside an FMU: the pythonfmu slaves and their FMI glue.  The build bundles this
package whole into every FMU (under a hashed name, :mod:`pneumaroll.fmus.builder.build`), so a
module here imports only the standard library, pythonfmu and this package (the bundled
physics is loaded by file location, :mod:`.bundle`)."""
