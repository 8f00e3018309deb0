/* Smoke test for the Embree 4 assembled by scripts/embree4-env.
 *
 * Builds one triangle, shoots rays at it with the Embree 4 query API
 * (rtcIntersect1 / rtcOccluded1 with argument structs) and checks the hit.
 * It then checks that the headers' build configuration (the parts that
 * change struct layouts) matches the library actually loaded:
 *   - RTCHit.instID / instPrimID layout (RTC_MAX_INSTANCE_LEVEL_COUNT,
 *     RTC_GEOMETRY_INSTANCE_ARRAY), through a one-level instance with a
 *     canary behind the RTCRayHit;
 *   - RTC_MIN_WIDTH (trailing field of RTCIntersectArguments), through
 *     rtcSetGeometryMaxRadiusScale, which the library rejects when it was
 *     built without min-width support.
 * Exits 0 and prints "embree4 smoke: OK" when everything matches.
 */
#include <embree4/rtcore.h>

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond, ...)                                                       \
  do {                                                                         \
    if (!(cond)) {                                                             \
      fprintf(stderr, "FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond);          \
      fprintf(stderr, __VA_ARGS__);                                            \
      fprintf(stderr, "\n");                                                   \
      failures++;                                                              \
    }                                                                          \
  } while (0)

static enum RTCError last_error = RTC_ERROR_NONE;

static void on_error(void *user, enum RTCError code, const char *msg) {
  (void)user;
  last_error = code;
  fprintf(stderr, "embree error %d: %s\n", (int)code, msg ? msg : "");
}

/* One triangle at z = 2, attached with geometry id `id`. */
static RTCScene triangle_scene(RTCDevice dev, unsigned id) {
  RTCScene scene = rtcNewScene(dev);
  RTCGeometry geom = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
  float *v = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                     RTC_FORMAT_FLOAT3, 3 * sizeof(float), 3);
  unsigned *idx = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0,
                                          RTC_FORMAT_UINT3,
                                          3 * sizeof(unsigned), 1);
  const float verts[9] = {-1.f, -1.f, 2.f, 1.f, -1.f, 2.f, 0.f, 1.f, 2.f};
  memcpy(v, verts, sizeof verts);
  idx[0] = 0;
  idx[1] = 1;
  idx[2] = 2;
  rtcCommitGeometry(geom);
  rtcAttachGeometryByID(scene, geom, id);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene);
  return scene;
}

static void init_rayhit(struct RTCRayHit *rh, float ox, float oy, float dz) {
  rh->ray.org_x = ox;
  rh->ray.org_y = oy;
  rh->ray.org_z = 0.f;
  rh->ray.tnear = 0.f;
  rh->ray.dir_x = 0.f;
  rh->ray.dir_y = 0.f;
  rh->ray.dir_z = dz;
  rh->ray.time = 0.f;
  rh->ray.tfar = INFINITY;
  rh->ray.mask = 0xFFFFFFFFu;
  rh->ray.id = 0;
  rh->ray.flags = 0;
  rh->hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh->hit.primID = RTC_INVALID_GEOMETRY_ID;
  for (unsigned l = 0; l < RTC_MAX_INSTANCE_LEVEL_COUNT; l++) {
    rh->hit.instID[l] = RTC_INVALID_GEOMETRY_ID;
  }
}

static void check_triangle(RTCDevice dev) {
  const unsigned id = 7;
  RTCScene scene = triangle_scene(dev, id);

  /* Hit: the ray at (0.25, -0.25) along +z meets the triangle at t = 2 with
   * barycentrics u = 0.4375, v = 0.375 (solved by hand from the vertices). */
  struct RTCIntersectArguments iargs;
  rtcInitIntersectArguments(&iargs);
  struct RTCRayHit rh;
  init_rayhit(&rh, 0.25f, -0.25f, 1.f);
  rtcIntersect1(scene, &rh, &iargs);
  printf("hit: geomID=%u primID=%u t=%.6f u=%.6f v=%.6f Ng=(%g, %g, %g)\n",
         rh.hit.geomID, rh.hit.primID, rh.ray.tfar, rh.hit.u, rh.hit.v,
         rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  const float tol = 1e-5f;
  CHECK(rh.hit.geomID == id, "geomID %u", rh.hit.geomID);
  CHECK(rh.hit.primID == 0, "primID %u", rh.hit.primID);
  CHECK(fabsf(rh.ray.tfar - 2.f) < tol, "t %g", rh.ray.tfar);
  CHECK(fabsf(rh.hit.u - 0.4375f) < tol, "u %g", rh.hit.u);
  CHECK(fabsf(rh.hit.v - 0.375f) < tol, "v %g", rh.hit.v);
  CHECK(rh.hit.Ng_x == 0.f && rh.hit.Ng_y == 0.f && rh.hit.Ng_z != 0.f,
        "Ng not along z");
  CHECK(rh.hit.instID[0] == RTC_INVALID_GEOMETRY_ID, "instID %u",
        rh.hit.instID[0]);

  /* Miss: same ray pointing away. */
  init_rayhit(&rh, 0.25f, -0.25f, -1.f);
  rtcIntersect1(scene, &rh, &iargs);
  printf("miss: geomID=%u t=%g\n", rh.hit.geomID, rh.ray.tfar);
  CHECK(rh.hit.geomID == RTC_INVALID_GEOMETRY_ID, "geomID %u", rh.hit.geomID);
  CHECK(isinf(rh.ray.tfar), "tfar %g", rh.ray.tfar);

  /* Occlusion: blocked segment sets tfar = -inf, short segment stays. */
  struct RTCOccludedArguments oargs;
  rtcInitOccludedArguments(&oargs);
  init_rayhit(&rh, 0.25f, -0.25f, 1.f);
  rtcOccluded1(scene, &rh.ray, &oargs);
  const float blocked = rh.ray.tfar;
  init_rayhit(&rh, 0.25f, -0.25f, 1.f);
  rh.ray.tfar = 1.5f;
  rtcOccluded1(scene, &rh.ray, &oargs);
  printf("occluded: long segment tfar=%g, short segment tfar=%g\n", blocked,
         rh.ray.tfar);
  CHECK(isinf(blocked) && blocked < 0.f, "blocked tfar %g", blocked);
  CHECK(rh.ray.tfar == 1.5f, "short tfar %g", rh.ray.tfar);

  rtcReleaseScene(scene);
}

static void check_instance_layout(RTCDevice dev) {
  const unsigned inst_id = 5;
  RTCScene inner = triangle_scene(dev, 3);
  RTCScene outer = rtcNewScene(dev);
  RTCGeometry inst = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_INSTANCE);
  rtcSetGeometryInstancedScene(inst, inner);
  const float xfm[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
  rtcCommitGeometry(inst);
  rtcAttachGeometryByID(outer, inst, inst_id);
  rtcReleaseGeometry(inst);
  rtcCommitScene(outer);

  /* A library built with more instance levels than the headers say writes
   * instPrimID (and deeper instID entries) further out: fill everything with
   * a pattern and watch what changes. */
  struct {
    struct RTCRayHit rh;
    unsigned char canary[256];
  } buf;
  memset(&buf, 0xAB, sizeof buf);
  init_rayhit(&buf.rh, 0.25f, -0.25f, 1.f);
  rtcIntersect1(outer, &buf.rh, NULL);

  printf("instance hit: geomID=%u instID[0]=%u", buf.rh.hit.geomID,
         buf.rh.hit.instID[0]);
#if defined(RTC_GEOMETRY_INSTANCE_ARRAY)
  printf(" instPrimID[0]=%u", buf.rh.hit.instPrimID[0]);
#endif
  printf("\n");
  CHECK(buf.rh.hit.geomID == 3, "geomID %u", buf.rh.hit.geomID);
  CHECK(buf.rh.hit.instID[0] == inst_id, "instID[0] %u", buf.rh.hit.instID[0]);
#if defined(RTC_GEOMETRY_INSTANCE_ARRAY)
  CHECK(buf.rh.hit.instPrimID[0] == 0,
        "instPrimID[0] = %#x: library instance layout differs from headers",
        buf.rh.hit.instPrimID[0]);
  const size_t used = offsetof(struct RTCRayHit, hit) +
                      offsetof(struct RTCHit, instPrimID) +
                      sizeof buf.rh.hit.instPrimID;
#else
  const size_t used = offsetof(struct RTCRayHit, hit) +
                      offsetof(struct RTCHit, instID) +
                      sizeof buf.rh.hit.instID;
#endif
  const unsigned char *bytes = (const unsigned char *)&buf;
  size_t touched = 0;
  for (size_t k = used; k < sizeof buf; k++) {
    touched += bytes[k] != 0xAB;
  }
  printf("bytes written past the RTCHit fields: %zu\n", touched);
  CHECK(touched == 0, "library wrote %zu bytes past the header's RTCHit",
        touched);

  rtcReleaseScene(outer);
  rtcReleaseScene(inner);
}

static void check_min_width(RTCDevice dev) {
  RTCGeometry geom = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_SPHERE_POINT);
  last_error = RTC_ERROR_NONE;
  fprintf(stderr, "(an 'invalid operation' error next means the library has "
                  "no min-width support)\n");
  rtcSetGeometryMaxRadiusScale(geom, 2.f);
  const int lib_min_width = last_error == RTC_ERROR_NONE;
  printf("min-width: library %s, headers RTC_MIN_WIDTH=%d\n",
         lib_min_width ? "on" : "off", (int)RTC_MIN_WIDTH);
  CHECK(lib_min_width == (RTC_MIN_WIDTH != 0),
        "RTCIntersectArguments layout differs (min width)");
  rtcReleaseGeometry(geom);
}

int main(void) {
  RTCDevice dev = rtcNewDevice(NULL);
  if (!dev) {
    fprintf(stderr, "rtcNewDevice failed: error %d\n", (int)rtcGetDeviceError(NULL));
    return 1;
  }
  rtcSetDeviceErrorFunction(dev, on_error, NULL);

  const long lib_version = (long)rtcGetDeviceProperty(dev, RTC_DEVICE_PROPERTY_VERSION);
  printf("headers %s (RTC_VERSION %d), library %ld\n", RTC_VERSION_STRING,
         RTC_VERSION, lib_version);
  printf("config: RTC_MAX_INSTANCE_LEVEL_COUNT=%d RTC_GEOMETRY_INSTANCE_ARRAY=%s "
         "RTC_MIN_WIDTH=%d, sizeof(RTCRayHit)=%zu\n",
         (int)RTC_MAX_INSTANCE_LEVEL_COUNT,
#if defined(RTC_GEOMETRY_INSTANCE_ARRAY)
         "on",
#else
         "off",
#endif
         (int)RTC_MIN_WIDTH, sizeof(struct RTCRayHit));
  printf("ray masks: %s\n",
         rtcGetDeviceProperty(dev, RTC_DEVICE_PROPERTY_RAY_MASK_SUPPORTED) ? "on" : "off");
  CHECK(lib_version / 10000 == 4, "library major version %ld", lib_version / 10000);
  CHECK(lib_version >= RTC_VERSION, "library %ld older than headers %d",
        lib_version, RTC_VERSION);

  check_triangle(dev);
  check_instance_layout(dev);
  check_min_width(dev);

  rtcReleaseDevice(dev);
  if (failures) {
    printf("embree4 smoke: %d check(s) FAILED\n", failures);
    return 1;
  }
  printf("embree4 smoke: OK\n");
  return 0;
}
