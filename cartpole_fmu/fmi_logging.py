"""The FMI 2.0 callbacks of this project's importers (the co-simulation master, the sweep, the
linearization, the tests): a logger that keeps what the FMU says, so that a refused call can say
why, and the memory functions FMPy provides."""

from __future__ import annotations

from ctypes import byref


class MessageLog:
    """An fmi2CallbackLogger that keeps the FMU's messages (with the instance's name in front
    when `name_instances`, for loggers shared by several FMUs)."""

    def __init__(self, name_instances: bool = False):
        self.messages: list[str] = []
        self.name_instances = name_instances

    def __call__(self, component, instance_name, status, category, message):
        text = message.decode(errors="replace")
        self.messages.append(f"[{instance_name.decode(errors='replace')}] {text}" if self.name_instances else text)


def callbacks(logger):
    """fmi2CallbackFunctions whose logger is `logger` (a MessageLog, or any callable with the
    logger's arguments). FMPy's C proxy formats the FMU's printf-style message before `logger`
    sees it. Keep the returned object alive as long as the instance."""
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy

    functions = fmi2CallbackFunctions()
    functions.logger = fmi2CallbackLoggerTYPE(logger)
    functions.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    functions.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(functions))
    return functions
