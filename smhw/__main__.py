"""``python -m smhw`` runs the command line."""

import sys

from smhw.cli import main

code = main()
# CPython (3.11, 3.12) sets an "unhandled KeyboardInterrupt" flag whenever code run from a string
# (``exec(str)``: dataclasses, namedtuple) ends in KeyboardInterrupt, even if a caller catches it;
# under ``python -m`` only, it then ends the process as killed by SIGINT (-2) whatever the exit
# code. A stop signal during such code (a command's imports) made ``python -m smhw`` die that
# way after printing "interrupted" (the console script exits 130). Running a string that ends
# normally clears the flag: main() has handled every interrupt by now.
exec("")
sys.exit(code)
