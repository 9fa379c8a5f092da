/* A last-in-first-out pool for the generated solvers' heap requests (see vn_pool.h). The
 * driver makes a controller's pool the active one around its solver calls; a request that
 * does not fit, or one made with no pool active (a solver's set-up in vn_create), goes to the
 * C library, counted when a pool was active. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "vn_pool_impl.h"

vn_pool* vn_pool_active = NULL;

#define VN_ALIGN 64
typedef struct { size_t prev; size_t freed; } vn_block;   /* header, VN_ALIGN bytes reserved */
#define VN_NONE ((size_t) -1)

void vn_pool_init(vn_pool* p, unsigned char* base, size_t size) {
  p->base = base; p->size = size; p->top = 0; p->last = VN_NONE; p->fallbacks = 0; p->peak = 0;
}

void* vn_pool_malloc(size_t n) {
  vn_pool* p = vn_pool_active;
  if (p != NULL) {
    size_t need = VN_ALIGN + (n + VN_ALIGN - 1) / VN_ALIGN * VN_ALIGN;
    if (p->top + need <= p->size) {
      vn_block* b = (vn_block*) (p->base + p->top);
      b->prev = p->last; b->freed = 0;
      p->last = p->top; p->top += need;
      if (p->top > p->peak) p->peak = p->top;
      return p->base + p->last + VN_ALIGN;
    }
    p->fallbacks++;
  }
  return malloc(n);
}

void* vn_pool_calloc(size_t n, size_t size) {
  void* q;
  if (size != 0 && n > SIZE_MAX / size) return NULL;
  q = vn_pool_malloc(n * size);
  if (q != NULL) memset(q, 0, n * size);
  return q;
}

void vn_pool_free(void* q) {
  vn_pool* p = vn_pool_active;
  unsigned char* c = (unsigned char*) q;
  if (q == NULL) return;
  if (p != NULL && c >= p->base && c < p->base + p->size) {
    ((vn_block*) (c - VN_ALIGN))->freed = 1;
    while (p->last != VN_NONE && ((vn_block*) (p->base + p->last))->freed) {
      p->top = p->last;
      p->last = ((vn_block*) (p->base + p->last))->prev;
    }
    return;
  }
  free(q);
}
