"""Reading and writing: the :class:`~phantomeos_cli.io.dump.Dump` container, the readers (native, HDF5,
sarracen, DataFrames), the .in files and the writers (HDF5, native copies).  Nothing is imported here."""
