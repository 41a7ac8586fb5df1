/*
 * What the package's compiled modules (rfp_sim/sim/_kernel.c, rfp_sim/polytope/_margins.c,
 * rfp_sim/env/_step_summary.c) share: an exported C entry point that
 * rfp_sim/process/compiled.py loads through ctypes, the `<entry>_abi` function that reports the
 * sizes of the structs the entry point takes (checked before the first call, so a module built
 * from another version of its source is not used), the Python module stub setuptools builds
 * them as, and the most joints they take.
 */
#ifndef RFP_COMPILED_H
#define RFP_COMPILED_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#if defined(_WIN32)
#define RFP_EXPORT __declspec(dllexport)
#else
#define RFP_EXPORT __attribute__((visibility("default")))
#endif

/* The most joints of an arm (stack arrays); the Python callers send more to Python code. */
#define RFP_MAX_JOINTS 64

/* `int <entry>_abi(int *sizes)`: writes sizeof of each struct given and returns their count. */
#define RFP_ABI(entry, ...)                                                                  \
    RFP_EXPORT int entry##_abi(int *sizes) {                                                 \
        const int found[] = {__VA_ARGS__};                                                   \
        const int count = (int)(sizeof(found) / sizeof(found[0]));                           \
        for (int i = 0; i < count; ++i) sizes[i] = found[i];                                  \
        return count;                                                                        \
    }

/* The Python module `name` (an empty one: the code is reached through ctypes). */
#define RFP_PYTHON_MODULE(name, doc)                                                         \
    static struct PyModuleDef name##_definition = {PyModuleDef_HEAD_INIT, #name, doc, -1,     \
                                                   NULL, NULL, NULL, NULL, NULL};             \
    PyMODINIT_FUNC PyInit_##name(void) { return PyModule_Create(&name##_definition); }

#endif
