# kvp-server: HTTP handlers, DDS bridge, configuration, main (see README.md).
