/* spsc_ring.c: the single-producer single-consumer ring (daemon/core/spsc_ring.h). */
#include "daemon/core/spsc_ring.h"

#include <string.h>

int SPR_Init(spsc_ring *r, void *storage, size_t slot_size, unsigned nslots)
{
  if (nslots < 2 || (nslots & (nslots - 1)) != 0)
    return -1;
  r->storage = storage;
  r->slot_size = slot_size;
  r->stride = SPR_STRIDE(slot_size);
  r->mask = nslots - 1;
  atomic_init(&r->head, 0u);
  atomic_init(&r->tail, 0u);
  return 0;
}

static unsigned char *slot(spsc_ring *r, unsigned index)
{
  return r->storage + (size_t)(index & r->mask) * r->stride;
}

void *SPR_Claim(spsc_ring *r)
{
  const unsigned head = atomic_load_explicit(&r->head, memory_order_relaxed);
  /* acquire: the consumer's reads of the slot are done before we reuse it */
  const unsigned tail = atomic_load_explicit(&r->tail, memory_order_acquire);
  if (head - tail > r->mask)
    return NULL;
  return slot(r, head) + sizeof(size_t);
}

void SPR_Publish(spsc_ring *r, size_t len)
{
  const unsigned head = atomic_load_explicit(&r->head, memory_order_relaxed);
  const size_t n = len < r->slot_size ? len : r->slot_size;
  memcpy(slot(r, head), &n, sizeof n);
  /* release: the payload and its length are visible before the slot is */
  atomic_store_explicit(&r->head, head + 1u, memory_order_release);
}

const void *SPR_Peek(spsc_ring *r, size_t *len)
{
  const unsigned tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
  const unsigned head = atomic_load_explicit(&r->head, memory_order_acquire);
  if (head == tail)
    return NULL;
  const unsigned char *s = slot(r, tail);
  memcpy(len, s, sizeof *len);
  return s + sizeof(size_t);
}

void SPR_Release(spsc_ring *r)
{
  const unsigned tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
  atomic_store_explicit(&r->tail, tail + 1u, memory_order_release);
}

unsigned SPR_Pending(spsc_ring *r)
{
  return atomic_load_explicit(&r->head, memory_order_acquire) -
         atomic_load_explicit(&r->tail, memory_order_acquire);
}
