"""The test suite, laid out like the package: tests/model/ tests itd_pin/model/, and so on."""
