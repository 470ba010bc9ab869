"""Direct ctypes access to an FMU's FMI 2.0 functions, for tests that must make calls
FMPy's checking wrappers would refuse (NULL pointers, wrong states, raw statuses)."""

from __future__ import annotations

from ctypes import POINTER, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal = range(5)

# C signatures of the functions called directly
_R = POINTER(c_double)
_VR = POINTER(c_uint)
SIGNATURES = {
    "fmi2SetDebugLogging": [c_void_p, c_int, c_size_t, POINTER(c_char_p)],
    "fmi2SetupExperiment": [c_void_p, c_int, c_double, c_double, c_int, c_double],
    "fmi2EnterInitializationMode": [c_void_p],
    "fmi2ExitInitializationMode": [c_void_p],
    "fmi2Terminate": [c_void_p],
    "fmi2Reset": [c_void_p],
    "fmi2GetReal": [c_void_p, _VR, c_size_t, _R],
    "fmi2GetInteger": [c_void_p, _VR, c_size_t, POINTER(c_int)],
    "fmi2GetBoolean": [c_void_p, _VR, c_size_t, POINTER(c_int)],
    "fmi2GetString": [c_void_p, _VR, c_size_t, POINTER(c_char_p)],
    "fmi2SetReal": [c_void_p, _VR, c_size_t, _R],
    "fmi2SetInteger": [c_void_p, _VR, c_size_t, POINTER(c_int)],
    "fmi2SetBoolean": [c_void_p, _VR, c_size_t, POINTER(c_int)],
    "fmi2SetString": [c_void_p, _VR, c_size_t, POINTER(c_char_p)],
    "fmi2GetFMUstate": [c_void_p, POINTER(c_void_p)],
    "fmi2SetFMUstate": [c_void_p, c_void_p],
    "fmi2FreeFMUstate": [c_void_p, POINTER(c_void_p)],
    "fmi2SerializedFMUstateSize": [c_void_p, c_void_p, POINTER(c_size_t)],
    "fmi2SerializeFMUstate": [c_void_p, c_void_p, c_char_p, c_size_t],
    "fmi2DeSerializeFMUstate": [c_void_p, c_char_p, c_size_t, POINTER(c_void_p)],
    "fmi2GetDirectionalDerivative": [c_void_p, _VR, c_size_t, _VR, c_size_t, _R, _R],
    "fmi2EnterEventMode": [c_void_p],
    "fmi2NewDiscreteStates": [c_void_p, c_void_p],
    "fmi2EnterContinuousTimeMode": [c_void_p],
    "fmi2CompletedIntegratorStep": [c_void_p, c_int, POINTER(c_int), POINTER(c_int)],
    "fmi2SetTime": [c_void_p, c_double],
    "fmi2SetContinuousStates": [c_void_p, _R, c_size_t],
    "fmi2GetDerivatives": [c_void_p, _R, c_size_t],
    "fmi2GetEventIndicators": [c_void_p, _R, c_size_t],
    "fmi2GetContinuousStates": [c_void_p, _R, c_size_t],
    "fmi2GetNominalsOfContinuousStates": [c_void_p, _R, c_size_t],
    "fmi2SetRealInputDerivatives": [c_void_p, _VR, c_size_t, POINTER(c_int), _R],
    "fmi2GetRealOutputDerivatives": [c_void_p, _VR, c_size_t, POINTER(c_int), _R],
    "fmi2DoStep": [c_void_p, c_double, c_double, c_int],
    "fmi2CancelStep": [c_void_p],
    "fmi2GetStatus": [c_void_p, c_int, POINTER(c_int)],
    "fmi2GetRealStatus": [c_void_p, c_int, _R],
    "fmi2GetIntegerStatus": [c_void_p, c_int, POINTER(c_int)],
    "fmi2GetBooleanStatus": [c_void_p, c_int, POINTER(c_int)],
    "fmi2GetStringStatus": [c_void_p, c_int, POINTER(c_char_p)],
}


def raw(fmu, name, *args):
    """Call an FMI function of the FMU's library directly and return its status
    (no FMPy exception; works for ME-only functions on CS instances and vice versa)."""
    f = fmu.dll[name]  # a fresh function object: FMPy's own are left untouched
    f.argtypes = SIGNATURES[name]
    f.restype = c_int
    return f(*args)


def doubles(values):
    return (c_double * len(values))(*values)


def refs(values):
    return (c_uint * len(values))(*values)


def errors(log) -> list[str]:
    """The messages a LogCapture received with status fmi2Error."""
    return [m for status, _, m in log.messages if status == fmi2Error]
