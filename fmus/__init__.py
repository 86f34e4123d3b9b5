"""The FMU layer: what runs inside an FMU (:mod:`.runtime`), what builds FMUs
(:mod:`.builder`) and the FMUs' own C binary (``native/``)."""
