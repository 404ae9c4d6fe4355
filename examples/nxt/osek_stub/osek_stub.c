/* osek_stub.c: a stub OSEK kernel for testing examples/nxt on a host or under qemu-arm. It calls
 * StartupHook, then runs OSEK_STUB_CYCLES hyperperiods of the application's OSEK_STUB_SCHEDULE
 * (kernel_id.h), one task body after the other, and checks what an OSEK kernel would refuse: a task that
 * returns without TerminateTask, terminates holding a resource, takes a resource twice or releases one it
 * does not hold. It prints "osek_stub: ..." and exits 1 on the first such error, and
 * "osek_stub: <n> activations, 0 errors" at the end. Not for the NXT: there nxtOSEK is the kernel. */
#include <stdio.h>
#include <stdlib.h>
#include "kernel.h"
#include "kernel_id.h"

#ifndef OSEK_STUB_CYCLES
#define OSEK_STUB_CYCLES 8u
#endif

struct osek_stub_job {
    void (*body)(void);
    uint32_t count;
};

static const struct osek_stub_job schedule[] = OSEK_STUB_SCHEDULE;
static uint8_t held[OSEK_STUB_N_RESOURCES];
static uint32_t activation;
static int terminated;

static void fail(const char *what, unsigned res)
{
    printf("osek_stub: activation %lu: %s %u\n", (unsigned long)activation, what, res);
    exit(1);
}

uint32_t osek_stub_activation(void)
{
    return activation;
}

StatusType GetResource(ResourceType res)
{
    if (res >= OSEK_STUB_N_RESOURCES) {
        fail("GetResource of an unknown resource", res);
    }
    if (held[res]) {
        fail("GetResource of a resource already held", res);
    }
    held[res] = 1u;
    return E_OK;
}

StatusType ReleaseResource(ResourceType res)
{
    if (res >= OSEK_STUB_N_RESOURCES) {
        fail("ReleaseResource of an unknown resource", res);
    }
    if (!held[res]) {
        fail("ReleaseResource of a resource not held", res);
    }
    held[res] = 0u;
    return E_OK;
}

StatusType TerminateTask(void)
{
    uint32_t r;
    for (r = 0u; r < OSEK_STUB_N_RESOURCES; ++r) {
        if (held[r]) {
            fail("TerminateTask holding resource", (unsigned)r);
        }
    }
    terminated = 1;
    return E_OK;   /* a real kernel does not return; the task body must end right after the call */
}

int main(void)
{
    uint32_t c, j, k;
    StartupHook();
    for (c = 0u; c < (uint32_t)OSEK_STUB_CYCLES; ++c) {
        for (j = 0u; j < sizeof schedule / sizeof schedule[0]; ++j) {
            for (k = 0u; k < schedule[j].count; ++k) {
                terminated = 0;
                schedule[j].body();
                if (!terminated) {
                    fail("task returned without TerminateTask, job", (unsigned)j);
                }
                ++activation;
            }
        }
    }
    printf("osek_stub: %lu activations, 0 errors\n", (unsigned long)activation);
    return 0;
}
