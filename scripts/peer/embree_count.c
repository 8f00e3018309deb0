/* Counts the rays Mitsuba 3 asks its bundled Embree for: a preload library that
 * interposes the packet and single-ray queries of the `mitsuba`-namespaced Embree 3 in
 * Mitsuba's wheel, counts calls and valid lanes, forwards each call, and appends one
 * line of totals to the file named by EMBREE_COUNT_OUT at exit. Used by
 * scripts/peer-count-rays (docs/wavefront.md, "Rays per sample"); a development tool.
 * The real library is opened by path (EMBREE_COUNT_LIB), since Mitsuba loads it into a
 * local scope that RTLD_NEXT does not search. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>

static atomic_ulong calls[2][4], lanes[2][4]; /* [intersect, occluded][1, 4, 8, 16] */

static void *real(const char *sym) {
	static void *lib;
	if (!lib) {
		const char *path = getenv("EMBREE_COUNT_LIB");
		lib = path ? dlopen(path, RTLD_NOW | RTLD_NOLOAD) : NULL;
		if (!lib && path)
			lib = dlopen(path, RTLD_NOW);
		if (!lib) {
			fprintf(stderr, "embree_count: cannot open EMBREE_COUNT_LIB (%s)\n", path ? path : "unset");
			abort();
		}
	}
	void *f = dlsym(lib, sym);
	if (!f) {
		fprintf(stderr, "embree_count: no %s in %s\n", sym, getenv("EMBREE_COUNT_LIB"));
		abort();
	}
	return f;
}

typedef void (*packet_fn)(const int *, void *, void *, void *);
typedef void (*single_fn)(void *, void *, void *);

#define PACKET(NAME, SYM, KIND, SLOT, WIDTH)                                      \
	void NAME(const int *valid, void *s, void *c, void *r) __asm__(SYM);         \
	void NAME(const int *valid, void *s, void *c, void *r) {                     \
		static packet_fn f;                                                      \
		if (!f)                                                                  \
			f = (packet_fn)real(SYM);                                            \
		unsigned long n = 0;                                                     \
		for (int i = 0; i < WIDTH; i++)                                          \
			n += valid[i] != 0;                                                  \
		atomic_fetch_add(&calls[KIND][SLOT], 1);                                 \
		atomic_fetch_add(&lanes[KIND][SLOT], n);                                 \
		f(valid, s, c, r);                                                       \
	}
#define SINGLE(NAME, SYM, KIND)                                                   \
	void NAME(void *s, void *c, void *r) __asm__(SYM);                           \
	void NAME(void *s, void *c, void *r) {                                       \
		static single_fn f;                                                      \
		if (!f)                                                                  \
			f = (single_fn)real(SYM);                                            \
		atomic_fetch_add(&calls[KIND][0], 1);                                    \
		atomic_fetch_add(&lanes[KIND][0], 1);                                    \
		f(s, c, r);                                                              \
	}

SINGLE(i1, "_ZN7mitsuba13rtcIntersect1EPNS_10RTCSceneTyEPNS_19RTCIntersectContextEPNS_9RTCRayHitE", 0)
PACKET(i4, "_ZN7mitsuba13rtcIntersect4EPKiPNS_10RTCSceneTyEPNS_19RTCIntersectContextEPNS_10RTCRayHit4E", 0, 1, 4)
PACKET(i8, "_ZN7mitsuba13rtcIntersect8EPKiPNS_10RTCSceneTyEPNS_19RTCIntersectContextEPNS_10RTCRayHit8E", 0, 2, 8)
PACKET(i16, "_ZN7mitsuba14rtcIntersect16EPKiPNS_10RTCSceneTyEPNS_19RTCIntersectContextEPNS_11RTCRayHit16E", 0, 3, 16)
SINGLE(o1, "_ZN7mitsuba12rtcOccluded1EPNS_10RTCSceneTyEPNS_19RTCIntersectContextEPNS_6RTCRayE", 1)
PACKET(o4, "_ZN7mitsuba12rtcOccluded4EPKiPNS_10RTCSceneTyEPNS_19RTCIntersectContextEPNS_7RTCRay4E", 1, 1, 4)
PACKET(o8, "_ZN7mitsuba12rtcOccluded8EPKiPNS_10RTCSceneTyEPNS_19RTCIntersectContextEPNS_7RTCRay8E", 1, 2, 8)
PACKET(o16, "_ZN7mitsuba13rtcOccluded16EPKiPNS_10RTCSceneTyEPNS_19RTCIntersectContextEPNS_8RTCRay16E", 1, 3, 16)

__attribute__((destructor)) static void report(void) {
	const char *out = getenv("EMBREE_COUNT_OUT");
	FILE *f = out ? fopen(out, "a") : stderr;
	if (!f)
		return;
	for (int k = 0; k < 2; k++) {
		fprintf(f, "%s", k ? " occluded" : "intersect");
		for (int w = 0; w < 4; w++)
			fprintf(f, " %lu/%lu", calls[k][w], lanes[k][w]);
		fprintf(f, "%s", k ? "\n" : ";");
	}
	if (out)
		fclose(f);
}
