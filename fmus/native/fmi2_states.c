/* The FMI 2.0 FMU-state calls, forwarded to the binary's back end (fmi_core.h: the Python
 * binary's fmi_common.c, the native binary's model_state.c); shared by both FMI 2.0 binaries. */
#include "fmi2Functions.h"
#include "fmi_core.h"
#include "state_machine.h"

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{ return get_fmu_state(c, "fmi2GetFMUstate", CALL_GET_FMU_STATE, s); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{ return set_fmu_state(c, "fmi2SetFMUstate", CALL_SET_FMU_STATE, s); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{ return free_fmu_state(c, "fmi2FreeFMUstate", CALL_FREE_FMU_STATE, s); }

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{ return serialize_fmu_state(c, "fmi2SerializedFMUstateSize", CALL_SERIALIZE, s, size, 0, NULL, 0); }

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte out[], size_t size)
{
    size_t needed;
    return serialize_fmu_state(c, "fmi2SerializeFMUstate", CALL_SERIALIZE, s, &needed, 1, out, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte in[], size_t size, fmi2FMUstate *s)
{ return deserialize_fmu_state(c, "fmi2DeSerializeFMUstate", CALL_DESERIALIZE, in, size, s); }
