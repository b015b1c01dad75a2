"""Development tools of mrafsc, not installed with it: the scenario fuzzer and the generators of
the packaged model files (``python tools/<name>.py --help``)."""
