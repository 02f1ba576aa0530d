// setup: to be written.
