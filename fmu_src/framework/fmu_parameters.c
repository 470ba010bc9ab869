#include "fmu_parameters.h"

#include <math.h>

static bool in_range(double value, FmuRange range) {
    switch (range) {
    case FMU_POSITIVE: return isfinite(value) && value > 0.0;
    case FMU_NON_NEGATIVE: return isfinite(value) && value >= 0.0;
    case FMU_OPEN_UNIT: return value > 0.0 && value < 1.0;
    case FMU_FINITE: break;
    }
    return isfinite(value);
}

static const char *requirement(FmuRange range) {
    switch (range) {
    case FMU_POSITIVE: return "must be finite and > 0";
    case FMU_NON_NEGATIVE: return "must be finite and >= 0";
    case FMU_OPEN_UNIT: return "must lie in (0, 1)";
    case FMU_FINITE: break;
    }
    return "must be finite";
}

bool fmu_check_parameters(const FmuParameterRule *rules, size_t n_rules, const double *real, FmuInstance *log) {
    bool ok = true;
    for (size_t i = 0; i < n_rules; i++) {
        const FmuParameterRule *rule = &rules[i];
        if (in_range(real[rule->vr], rule->range)) continue;
        fmu_log_error(log, "parameter %s = %g is invalid: %s %s", rule->name, real[rule->vr], rule->meaning,
                      requirement(rule->range));
        ok = false;
    }
    return ok;
}

bool fmu_check_body_has_mass(const char *body, const char *m_name, double m, const char *rod_name, double m_rod,
                             FmuInstance *log) {
    if (m + m_rod > 0.0) return true;
    fmu_log_error(log, "parameters %s = %g and %s = %g are invalid: %s has no mass, %s + %s must be > 0 (one of "
                       "its point mass and its rod mass may be zero)",
                  m_name, m, rod_name, m_rod, body, m_name, rod_name);
    return false;
}

bool fmu_check_bodies(const FmuBodyRule *bodies, size_t n_bodies, const double *real, FmuInstance *log) {
    bool ok = true;
    for (size_t i = 0; i < n_bodies; i++) {
        const FmuBodyRule *b = &bodies[i];
        ok &= fmu_check_body_has_mass(b->body, b->m_name, real[b->m_vr], b->rod_name, real[b->rod_vr], log);
    }
    return ok;
}
