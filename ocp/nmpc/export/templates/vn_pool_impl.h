#ifndef VN_POOL_IMPL_H
#define VN_POOL_IMPL_H
#include <stddef.h>
typedef struct {
  unsigned char* base; size_t size, top, last, peak; long fallbacks;
} vn_pool;
extern vn_pool* vn_pool_active;
void vn_pool_init(vn_pool* p, unsigned char* base, size_t size);
#endif
