/* beacon_paths.h - one file name per beacon when a simulator runs several (--count N). */
#ifndef RD_HARNESS_BEACON_PATHS_H
#define RD_HARNESS_BEACON_PATHS_H

/* PATH for beacon k (1-based) of `count`: {n} -> k, {address} -> address (when address >= 0); a
 * name without a placeholder gets the suffix .k when count > 1. A malloc'ed string (exits when out
 * of memory). */
char *rh_beacon_path(const char *path, int k, int count, int address);

#endif
