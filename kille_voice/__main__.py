import sys

from kille_voice.cli import main

sys.exit(main())
