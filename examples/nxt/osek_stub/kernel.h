/* kernel.h: the part of the OSEK/VDX (nxtOSEK) API that examples/nxt/iswhm_task.c uses, written for this
 * example so that it builds without nxtOSEK. On the NXT, delete this directory and include nxtOSEK's
 * kernel.h and kernel_id.h instead: the names and signatures below are the OSEK 2.2.3 ones.
 * osek_stub.c implements them for tests on a host or under qemu-arm (docs/integration.md). */
#ifndef OSEK_STUB_KERNEL_H
#define OSEK_STUB_KERNEL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef uint8_t StatusType;
typedef uint8_t TaskType;
typedef uint8_t ResourceType;

#define E_OK ((StatusType)0u)
#define E_OS_ACCESS ((StatusType)1u)
#define E_OS_ID ((StatusType)3u)
#define E_OS_RESOURCE ((StatusType)6u)

/* TASK(Name) defines the body of task Name; DeclareTask(Name) declares it (OSEK 2.2.3, 13.2.5) */
#define TASK(name) void OSEK_TASK_##name(void)
#define DeclareTask(name) void OSEK_TASK_##name(void)
#define DeclareResource(name) extern const ResourceType name

void StartupHook(void);   /* the application's, called once before any task (OIL: STARTUPHOOK = TRUE) */
StatusType TerminateTask(void);
StatusType GetResource(ResourceType res);
StatusType ReleaseResource(ResourceType res);

/* the stub only: the number of the current task activation (0, 1, ...), which the stub board uses as
   its clock */
uint32_t osek_stub_activation(void);

#ifdef __cplusplus
}
#endif

#endif /* OSEK_STUB_KERNEL_H */
