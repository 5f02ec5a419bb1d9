"""`jaxrod.presets`: the command line's presets and config keys, the module `jaxrod.frontends.presets` under
its short name.

`import jaxrod` does not load it (the front ends are the top floor; the library needs none of them).
`jaxrod.presets`, `import jaxrod.presets` and `from jaxrod import presets` load this file, which puts
`jaxrod.frontends.presets` in its own place in `sys.modules`: one module under both names, so that
monkeypatching one reaches the other.
"""

import sys

from .frontends import presets

sys.modules[__name__] = presets
