"""Front ends: the command line (`cli`: `jaxrod run/resume/plot/info/presets`), its presets and config
keys (`presets`), and the demos of `make demo` (`demo`) and `make ring-demo` (`ring_demo`)."""
