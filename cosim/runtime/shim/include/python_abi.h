/*
 * The part of CPython's stable ABI (the limited API of 3.10) that python_slave.c calls, declared
 * here so that the slave library builds without Python's headers: on any machine, for any target,
 * with the same bytes (cosim/toolchain/prebuilt.py).  Every name is one of the stable ABI's
 * (PEP 384, "Doc/data/stable_abi.dat" of CPython), with the signature it has there; objects are
 * opaque and reference counts change through the functions Py_IncRef and Py_DecRef, never by
 * touching the object, so nothing here depends on a struct layout of any version.  The symbols
 * resolve against the libpython of the process (python_host.inc makes one available).
 */
#ifndef PYTHON_ABI_H
#define PYTHON_ABI_H

#include <stddef.h>
#include <sys/types.h>

typedef struct _object PyObject;
typedef ssize_t Py_ssize_t;
typedef enum { PyGILState_LOCKED, PyGILState_UNLOCKED } PyGILState_STATE;

extern struct _py_constant _Py_NoneStruct, _Py_TrueStruct, _Py_FalseStruct;
#define Py_None ((PyObject *)&_Py_NoneStruct)
#define Py_True ((PyObject *)&_Py_TrueStruct)
#define Py_False ((PyObject *)&_Py_FalseStruct)
extern PyObject *PyExc_TypeError, *PyExc_ValueError;
#define PyBUF_WRITE 0x200

void Py_IncRef(PyObject *);
void Py_DecRef(PyObject *);
#define Py_INCREF(o) Py_IncRef((PyObject *)(o))
#define Py_DECREF(o) Py_DecRef((PyObject *)(o))
#define Py_XDECREF(o) Py_DecRef((PyObject *)(o))  /* Py_DecRef(NULL) does nothing */

PyGILState_STATE PyGILState_Ensure(void);
void PyGILState_Release(PyGILState_STATE);

PyObject *PyErr_Occurred(void);
void PyErr_Clear(void);
void PyErr_Fetch(PyObject **, PyObject **, PyObject **);
void PyErr_NormalizeException(PyObject **, PyObject **, PyObject **);
int PyErr_ExceptionMatches(PyObject *);
PyObject *PyErr_NoMemory(void);
PyObject *PyErr_Format(PyObject *, const char *, ...);

PyObject *PyImport_ImportModule(const char *);
PyObject *PySys_GetObject(const char *);
PyObject *Py_BuildValue(const char *, ...);

PyObject *PyObject_GetAttrString(PyObject *, const char *);
PyObject *PyObject_GetAttr(PyObject *, PyObject *);
int PyObject_HasAttr(PyObject *, PyObject *);
int PyObject_SetAttr(PyObject *, PyObject *, PyObject *);
PyObject *PyObject_Type(PyObject *);
PyObject *PyObject_Str(PyObject *);
int PyObject_IsTrue(PyObject *);
PyObject *PyObject_Call(PyObject *, PyObject *, PyObject *);
PyObject *PyObject_CallObject(PyObject *, PyObject *);
PyObject *PyObject_CallMethodObjArgs(PyObject *, PyObject *, ...);
PyObject *PyObject_CallFunctionObjArgs(PyObject *, ...);

PyObject *PyFloat_FromDouble(double);
double PyFloat_AsDouble(PyObject *);
PyObject *PyLong_FromLong(long);
PyObject *PyLong_FromUnsignedLong(unsigned long);
long PyLong_AsLong(PyObject *);
PyObject *PyBool_FromLong(long);

PyObject *PyUnicode_FromString(const char *);
PyObject *PyUnicode_InternFromString(const char *);
const char *PyUnicode_AsUTF8AndSize(PyObject *, Py_ssize_t *);
PyObject *PyUnicode_AsUTF8String(PyObject *);
PyObject *PyBytes_FromStringAndSize(const char *, Py_ssize_t);
char *PyBytes_AsString(PyObject *);
int PyBytes_AsStringAndSize(PyObject *, char **, Py_ssize_t *);
Py_ssize_t PyBytes_Size(PyObject *);
PyObject *PyMemoryView_FromMemory(char *, Py_ssize_t, int);

PyObject *PyTuple_New(Py_ssize_t);
PyObject *PyList_New(Py_ssize_t);
Py_ssize_t PyList_Size(PyObject *);
PyObject *PyList_GetItem(PyObject *, Py_ssize_t);
int PyList_SetItem(PyObject *, Py_ssize_t, PyObject *);
int PyList_Insert(PyObject *, Py_ssize_t, PyObject *);
int PyList_Append(PyObject *, PyObject *);
int PyList_SetSlice(PyObject *, Py_ssize_t, Py_ssize_t, PyObject *);
PyObject *PySequence_GetItem(PyObject *, Py_ssize_t);
Py_ssize_t PySequence_Size(PyObject *);
int PySequence_Contains(PyObject *, PyObject *);

#endif
