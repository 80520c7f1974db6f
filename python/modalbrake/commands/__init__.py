"""Subcommands of the ``modalbrake`` command line, one module each.

Every module listed in ``COMMANDS`` defines ``add_parser(subparsers)``, which adds its
subcommand and sets ``run=function(args) -> exit code``. A new subcommand is a new
module plus its name here.
"""

COMMANDS = ["reproduce", "plan", "limits", "annexb", "map", "ssm_demo", "optimal", "path_demo"]

#: The pip extras each subcommand needs beyond the default install (modalbrake/extras.py).
EXTRAS_OF = {"reproduce": ["study"], "annexb": ["study"], "map": ["map"], "ssm_demo": ["study"], "optimal": ["study"],
            "path_demo": ["study"]}
