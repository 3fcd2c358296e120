/*
 * The slave library's interface to the fronts: python_slave.c serves it, fmi2_front.c and
 * fmi3_front.c call it (python_host.inc binds it).  It speaks no standard: a status is a
 * SlaveStatus (the numbers FMI 2.0 and FMI 3.0 share, OK to Fatal), a Boolean an int, a value
 * reference an unsigned int; and every message the slave library writes names the function of the
 * standard that is calling, from the SlaveNames its front gives at instantiation, so that nothing
 * is rewritten on its way to the host.
 *
 * The library keeps the time of the instance (the independent variable: the start time, then the
 * end of each step taken, or its start for a refused one, or the time a model exchange host set;
 * 0 after a reset), saved and restored with its FMU states, and serialized after the slave's own
 * bytes as eight more.  Its states are the one registry of the states an FMU handed out, whichever
 * standard asks.
 *
 * Model exchange (an instance made with model_exchange set, of a slave that offers it): the time,
 * the vectors of the continuous part (which SlaveVector names: the states read or set, their
 * derivatives, the event indicators, the states' nominals), the two modes, the event iteration's
 * update and the completed integrator step, each the slave's method of PythonFMU3's name
 * (python_slave_exchange.inc).
 */
#ifndef SLAVE_API_H
#define SLAVE_API_H

#include <stddef.h>

typedef enum { SLAVE_OK, SLAVE_WARNING, SLAVE_DISCARD, SLAVE_ERROR, SLAVE_FATAL, SLAVE_PENDING } SlaveStatus;

/* The calling standard's words: its prefix ("fmi2"), with which a status is named ("fmi2Discard"),
 * and the name of each of its functions the slave library's messages mention. */
typedef struct {
    const char *standard;
    const char *instantiate, *setup, *enter_initialization, *exit_initialization, *terminate, *reset, *do_step;
    const char *get_real, *set_real, *get_integer, *set_integer, *get_boolean, *set_boolean, *get_string, *set_string;
    const char *get_state, *set_state, *free_state, *state_size, *serialize_state, *deserialize_state;
    const char *set_time, *vector[5], *enter_event_mode, *enter_continuous_time_mode, *update_discrete_states,
               *completed_integrator_step;  /* model exchange; vector[] by SlaveVector */
} SlaveNames;

/* What slave_vector reads or writes. */
typedef enum { SLAVE_STATES, SLAVE_SET_STATES, SLAVE_DERIVATIVES, SLAVE_EVENT_INDICATORS, SLAVE_NOMINALS } SlaveVector;

/* What the event iteration's update answers (FMI 2.0's fmi2EventInfo, FMI 3.0's outputs of
 * fmi3UpdateDiscreteStates), each flag 0 or 1. */
typedef struct {
    int need_update, terminate, nominals_changed, values_changed, next_event_defined;
    double next_event_time;
} SlaveEvents;

/* A message for the host: the front filters it (debug logging, categories) and passes it on. */
typedef void SlaveLogger(void *environment, const char *instance, int status, const char *category, const char *message);

/* Every function of the interface: its name, its result, its parameters. */
#define SLAVE_FUNCTIONS(X) \
    X(slave_instantiate, void *, (const char *instance, const char *resources, int visible, int logging_on, \
                                  SlaveLogger *log, void *environment, const SlaveNames *names, int model_exchange)) \
    X(slave_free, void, (void *slave)) \
    X(slave_set_logging, void, (void *slave, int on)) \
    X(slave_setup, int, (void *slave, int tolerance_defined, double tolerance, double start, int stop_defined, double stop)) \
    X(slave_enter_initialization, int, (void *slave)) \
    X(slave_exit_initialization, int, (void *slave)) \
    X(slave_terminate, int, (void *slave)) \
    X(slave_reset, int, (void *slave)) \
    X(slave_do_step, int, (void *slave, double t, double h)) \
    X(slave_get_real, int, (void *slave, const unsigned int vr[], size_t n, double value[])) \
    X(slave_set_real, int, (void *slave, const unsigned int vr[], size_t n, const double value[])) \
    X(slave_get_integer, int, (void *slave, const unsigned int vr[], size_t n, int value[])) \
    X(slave_set_integer, int, (void *slave, const unsigned int vr[], size_t n, const int value[])) \
    X(slave_get_boolean, int, (void *slave, const unsigned int vr[], size_t n, int value[])) \
    X(slave_set_boolean, int, (void *slave, const unsigned int vr[], size_t n, const int value[])) \
    X(slave_get_string, int, (void *slave, const unsigned int vr[], size_t n, const char *value[])) \
    X(slave_set_string, int, (void *slave, const unsigned int vr[], size_t n, const char *const value[])) \
    X(slave_get_state, int, (void *slave, void **state)) \
    X(slave_set_state, int, (void *slave, void *state)) \
    X(slave_free_state, int, (void *slave, void **state)) \
    X(slave_state_size, int, (void *slave, void *state, size_t *size)) \
    X(slave_serialize_state, int, (void *slave, void *state, unsigned char bytes[], size_t size)) \
    X(slave_deserialize_state, int, (void *slave, const unsigned char bytes[], size_t size, void **state)) \
    X(slave_time, double, (void *slave)) \
    X(slave_terminated, int, (void *slave)) \
    X(slave_set_time, int, (void *slave, double t)) \
    X(slave_vector, int, (void *slave, int which, double values[], size_t n)) \
    X(slave_count, int, (void *slave, int which, size_t *n)) \
    X(slave_enter_mode, int, (void *slave, int event_mode)) \
    X(slave_update_discrete_states, int, (void *slave, SlaveEvents *events)) \
    X(slave_completed_integrator_step, int, (void *slave, int *enter_event_mode, int *terminate))

#define SLAVE_TYPE(name, result, parameters) typedef result name##TYPE parameters;
SLAVE_FUNCTIONS(SLAVE_TYPE)
#undef SLAVE_TYPE

#endif
