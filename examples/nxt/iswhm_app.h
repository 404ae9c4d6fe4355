/* iswhm_app.h: what TaskISWHM publishes (under ResHealth) for the other tasks of the application. */
#ifndef ISWHM_EXAMPLE_APP_H
#define ISWHM_EXAMPLE_APP_H

#include <stdint.h>
#include "iswhm_eval.h"
#include "rover_tables.h"

#ifdef __cplusplus
extern "C" {
#endif

struct iswhm_app_health {
    iswhm_prob_t post[ROVER_N_HEALTH_STATES];   /* raw health posteriors, ROVER_POST_* order */
    uint8_t below_floor;                         /* 1: P(e) below the certified floor, bound not covered */
    uint8_t stop;                                /* rover: the touch sensor is believed stuck closed */
    uint32_t fault;                              /* the most likely fault slot (iswhm_fault_var/_state) */
    uint16_t fault_quanta;                       /* its posterior in telemetry quanta */
    uint32_t errors;                             /* API calls that returned an error, since start */
    uint32_t cycles;                             /* TaskISWHM runs */
};

extern struct iswhm_app_health iswhm_app_health;

#ifdef __cplusplus
}
#endif

#endif /* ISWHM_EXAMPLE_APP_H */
