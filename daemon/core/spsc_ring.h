/*
 * spsc_ring.h: a single-producer single-consumer ring of fixed-size slots,
 * lock-free (C11 atomics), over storage the caller provides: how the LCM
 * thread hands body states and commands to the loop thread, and the loop
 * thread its log lines to the logger thread, without a lock either side
 * could wait on and without allocating.
 *
 * One thread produces (SPR_Claim, then SPR_Publish), one consumes
 * (SPR_Peek, then SPR_Release). A full ring refuses the claim: the
 * producer decides whether to wait (a command) or drop and count (a log
 * line).
 */
#ifndef HEXFORCE_DAEMON_HANDOFF_H
#define HEXFORCE_DAEMON_HANDOFF_H

#include <stdatomic.h>
#include <stddef.h>

typedef struct {
  unsigned char *storage;       /* nslots * stride bytes, the caller's */
  size_t slot_size;             /* payload bytes a slot holds */
  size_t stride;                /* payload plus its length, aligned */
  unsigned mask;                /* nslots - 1 */
  _Atomic unsigned head;        /* slots published (the producer's) */
  _Atomic unsigned tail;        /* slots released (the consumer's) */
} spsc_ring;

/* The storage a ring of nslots slots of slot_size bytes needs. */
#define SPR_STRIDE(slot_size) ((((slot_size) + sizeof(size_t)) + 15u) & ~(size_t)15u)
#define SPR_STORAGE(slot_size, nslots) (SPR_STRIDE(slot_size) * (nslots))

/* Sets up r over storage (SPR_STORAGE(slot_size, nslots) bytes, 16-byte
 * aligned). Returns 0, or -1 if nslots is not a power of two >= 2. */
int SPR_Init(spsc_ring *r, void *storage, size_t slot_size, unsigned nslots);

/* Producer: the next free slot to fill (slot_size bytes), or NULL if the
 * ring is full. */
void *SPR_Claim(spsc_ring *r);
/* Producer: the claimed slot, len bytes of it, is now the consumer's. */
void SPR_Publish(spsc_ring *r, size_t len);

/* Consumer: the oldest published slot and its length, or NULL if none. */
const void *SPR_Peek(spsc_ring *r, size_t *len);
/* Consumer: done with the slot SPR_Peek returned. */
void SPR_Release(spsc_ring *r);

/* Slots published and not yet released (either side; a snapshot). */
unsigned SPR_Pending(spsc_ring *r);

#endif
