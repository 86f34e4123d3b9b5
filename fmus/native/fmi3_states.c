/* The FMI 3.0 FMU-state calls, forwarded to the binary's back end (fmi_core.h: the Python
 * binary's fmi_common.c, the native binary's model_state.c); shared by both FMI 3.0 binaries. */
#include "fmi3Functions.h"
#include "fmi_core.h"
#include "state_machine3.h"

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *s)
{ return get_fmu_state(instance, "fmi3GetFMUState", C_GET_STATE, s); }
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState s)
{ return set_fmu_state(instance, "fmi3SetFMUState", C_SET_STATE, s); }
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *s)
{ return free_fmu_state(instance, "fmi3FreeFMUState", C_FREE_STATE, s); }

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState s, size_t *size)
{ return serialize_fmu_state(instance, "fmi3SerializedFMUStateSize", C_SERIALIZE, s, size, 0, NULL, 0); }

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState s, fmi3Byte out[], size_t size)
{
    size_t needed;
    return serialize_fmu_state(instance, "fmi3SerializeFMUState", C_SERIALIZE, s, &needed, 1, out, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte in[], size_t size, fmi3FMUState *s)
{ return deserialize_fmu_state(instance, "fmi3DeserializeFMUState", C_DESERIALIZE, in, size, s); }
