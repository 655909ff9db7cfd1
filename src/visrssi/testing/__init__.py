"""Support shared by the tests and the benchmarks: project copies to run the workflow in, toy worlds
for the unit tests, a child-process runner for the services, interleaved timing. Not used by the pipeline."""
