"""The decision rules as dependency-free C for a robot's microcontroller (``docs/firmware.md``).

The C sources in this package are package data; :mod:`weaverbots.firmware.generate`
is the one Python module: it configures them for a parameter set, writes them
out, builds them, and evaluates the model on the C code's 16-bit random
numbers. The hardware-in-the-loop driver that lets an engine call the compiled
controller is :mod:`weaverbots.engines.hil`.
"""

from .generate import (FirmwareConfig, FirmwareError, Timer16, configure, decide16, measure_sizes,
                       write_firmware)

__all__ = ["FirmwareConfig", "FirmwareError", "Timer16", "configure", "decide16", "measure_sizes",
           "write_firmware"]
