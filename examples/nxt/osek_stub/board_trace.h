/* board_trace.h: the recorded raw signals board_stub.c replays: board_trace_rows rows of
 * BOARD_TRACE_SIGNALS values (ROVER_PP_SIG_* order), one row per task activation. The tests write a
 * board_trace.c; osek_stub/demo_trace.c is a short one to run the example by hand. */
#ifndef ISWHM_EXAMPLE_BOARD_TRACE_H
#define ISWHM_EXAMPLE_BOARD_TRACE_H

#include <stdint.h>
#include "rover_preprocess.h"

#define BOARD_TRACE_SIGNALS ((uint32_t)ROVER_PP_N_SIGNALS)

#ifdef __cplusplus
extern "C" {
#endif

extern const int32_t board_trace[];
extern const uint32_t board_trace_rows;

#ifdef __cplusplus
}
#endif

#endif /* ISWHM_EXAMPLE_BOARD_TRACE_H */
