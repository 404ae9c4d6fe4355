/* board.h: the NXT I/O the example needs, three calls. On the NXT implement them with nxtOSEK's ecrobot
 * API (motor counts, sonar, touch, battery, the HiTechnic accelerometer; Bluetooth for the packet; the
 * LCD); osek_stub/board_stub.c implements them for the tests from a recorded trace. */
#ifndef ISWHM_EXAMPLE_BOARD_H
#define ISWHM_EXAMPLE_BOARD_H

#include <stdint.h>
#include "iswhm_eval.h"

#ifdef __cplusplus
extern "C" {
#endif

/* the raw value of preprocessing signal `signal` (ROVER_PP_SIG_* of rover_preprocess.h) now, in the units
   the spec's evidence mappings use (degrees, cm, mV, counts, 0/1 flags of the executive) */
int32_t board_signal(uint32_t signal);
/* send one telemetry packet (n = ISWHM_TELEMETRY_BYTES) */
void board_send(const uint8_t *packet, uint32_t n);
/* show the cycle's health posteriors (raw words, ROVER_POST_* order), the below-floor flag and the
   number of API calls that returned an error this cycle */
void board_display(const iswhm_prob_t *post, uint32_t n, int below_floor, uint32_t errors);

#ifdef __cplusplus
}
#endif

#endif /* ISWHM_EXAMPLE_BOARD_H */
