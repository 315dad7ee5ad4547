"""Preset plants as commented ``.lsys`` files (see ``docs/lsystem.md``); ``pp.presets()`` lists them."""
