/* The solvers' heap requests served from the controller's own pool (included before every
 * generated source: the CasADi-generated hpipm interface allocates its workspace on each QP). */
#ifndef VN_POOL_H
#define VN_POOL_H
#include <stddef.h>
#include <stdlib.h>
void* vn_pool_malloc(size_t n);
void* vn_pool_calloc(size_t n, size_t size);
void vn_pool_free(void* p);
#define malloc(n) vn_pool_malloc(n)
#define calloc(n, s) vn_pool_calloc(n, s)
#define free(p) vn_pool_free(p)
#endif
