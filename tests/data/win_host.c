/* A minimal Windows FMI host for the win64 binary under Wine (tests/test_native_binary.py):
 * LoadLibrary, fmi2GetVersion, fmi2Instantiate, fmi2FreeInstance; prints what it got.
 * argv: <dll> <resources URI> <guid> */
#include <windows.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env; (void)category;
    printf("[%s %d] %s\n", name, status, message);
}

int main(int argc, char **argv)
{
    if (argc < 4) return 2;
    HMODULE lib = LoadLibraryA(argv[1]);
    if (!lib) { printf("LoadLibrary failed: %lu\n", GetLastError()); return 1; }
    fmi2GetVersionTYPE *version = (fmi2GetVersionTYPE *)GetProcAddress(lib, "fmi2GetVersion");
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)GetProcAddress(lib, "fmi2Instantiate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)GetProcAddress(lib, "fmi2FreeInstance");
    if (!version || !instantiate || !free_instance) { puts("missing FMI functions"); return 1; }
    printf("fmi2GetVersion: %s\n", version());
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("wine", fmi2CoSimulation, argv[3], argv[2], &callbacks, fmi2False, fmi2True);
    printf("instance: %s\n", c ? "created" : "none");
    if (c) free_instance(c);
    fflush(stdout);
    return 0;
}
