/* kernel_id.h: the task set of the example, as nxtOSEK's OIL compiler would generate it from
 * rover.oil (TaskSample every 10 ms, TaskISWHM every 500 ms; resources ResEvidence and ResHealth).
 * On the NXT the OIL file is the source of truth and this header is generated; the stub kernel reads
 * the schedule below instead (docs/integration.md). */
#ifndef ISWHM_EXAMPLE_KERNEL_ID_H
#define ISWHM_EXAMPLE_KERNEL_ID_H

#include "kernel.h"

#ifdef __cplusplus
extern "C" {
#endif

DeclareTask(TaskSample);
DeclareTask(TaskISWHM);

#define ResEvidence ((ResourceType)0u)   /* the preprocessing's ring buffers (TaskSample, TaskISWHM) */
#define ResHealth ((ResourceType)1u)     /* iswhm_app_health, read by the control tasks */
#define OSEK_STUB_N_RESOURCES 2u

/* the stub kernel's hyperperiod (500 ms): 50 activations of TaskSample, then one of TaskISWHM */
#define OSEK_STUB_SCHEDULE { { OSEK_TASK_TaskSample, 50u }, { OSEK_TASK_TaskISWHM, 1u } }

#ifdef __cplusplus
}
#endif

#endif /* ISWHM_EXAMPLE_KERNEL_ID_H */
