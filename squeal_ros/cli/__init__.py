"""The command-line tools of squeal_ros (console-script names in setup.py)."""
