/* A native model's messages to the host (model.h's ModelContext.log): one line, an error
 * ("lead: why"), and the discard of a step in the words the Python slaves use ("step from
 * t = ... discarded: why"). */
#ifndef PNEUMAROLL_MODEL_MESSAGES_H
#define PNEUMAROLL_MODEL_MESSAGES_H
#include <stdio.h>

#include "model.h"

static inline void say(const ModelContext *ctx, int status, const char *text)
{
    if (ctx && ctx->log) ctx->log(ctx->env, status, text);
}

static inline int log_error(const ModelContext *ctx, const char *lead, const char *why)
{
    char text[1200];
    snprintf(text, sizeof text, "%s: %s", lead, why);
    say(ctx, MODEL_ERROR, text);
    return MODEL_ERROR;
}

static inline int discard(const ModelContext *ctx, double t, double h, const char *why)
{
    char text[1200];
    snprintf(text, sizeof text, "step from t = %.17g by %.17g s discarded: %s", t, h, why);
    say(ctx, MODEL_DISCARD, text);
    return MODEL_DISCARD;
}
#endif
