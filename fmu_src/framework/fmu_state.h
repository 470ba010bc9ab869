/* FMU state snapshots as a portable, pointer-free byte string.
 *
 * Format version 2 (all integers little-endian, reals IEEE-754 binary64 little-endian):
 *
 *   bytes  content
 *   8      magic "FMUSTATE"
 *   4      format version (2)
 *   4      total length of the byte string, checksum included
 *   2 + n  model identifier (u16 length, then the characters, no terminator)
 *   2 + n  GUID (same encoding)
 *   4      interface: 0 Model Exchange, 1 Co-Simulation
 *   4      life-cycle state (FmuState bit)
 *   4      flags: bit 0 stopTimeDefined, bit 1 toleranceDefined, bit 2 stiffness warning given
 *   5 x 8  time, startTime, stopTime, tolerance, last successful time
 *   4 + 8r Real values by value reference (u32 count r, then the values)
 *   4 + 4i Integer values (u32 count i, then i32 values)
 *   4 + b  Boolean values (u32 count b, then one byte 0 or 1 each)
 *   4 + 8m model state (u32 count m, then the doubles of model_get_state)
 *   2 x 8  integrator: step-size proposal, error of the last accepted step (OdeCarry)
 *   2 x 4  integrator: stiffness-test counters (u32)
 *   4      CRC-32 (IEEE 802.3) of all preceding bytes
 *
 * Everything a Co-Simulation step depends on is in here: the state, inputs and parameters,
 * and what the integrator carries from one step to the next, so a restored instance
 * continues bit for bit as the saved one would have. Version 1 (without the integrator's
 * memory) is refused with a message: it cannot say how the saved run would have gone on. */
#ifndef FMU_STATE_H
#define FMU_STATE_H

#include <stdbool.h>
#include <stddef.h>

#include "fmu_instance.h"

#define FMU_STATE_FORMAT_VERSION 2u

/* Bytes that fmu_state_write needs for this instance. */
size_t fmu_state_size(const FmuInstance *instance);

/* Write the snapshot; out must hold fmu_state_size bytes. */
void fmu_state_write(const FmuInstance *instance, unsigned char *out);

/* Check that bytes[0 .. size) is a valid snapshot for this instance's model and
 * interface, without changing anything. On refusal, why says what is wrong. */
bool fmu_state_check(const FmuInstance *instance, const unsigned char *bytes, size_t size, char *why,
                     size_t why_size);

/* Restore a snapshot that fmu_state_check accepted. False (with a log message)
 * when the model refuses its part; the instance is then unchanged. */
bool fmu_state_restore(FmuInstance *instance, const unsigned char *bytes, size_t size);

#endif
