/*
 * host_logger.h - the FMI logger of the C hosts in this folder (python_host.c,
 * thread_host.c): every message on stderr as "[status] instance: text".
 */
#ifndef EME_HOST_LOGGER_H
#define EME_HOST_LOGGER_H

#include <stdarg.h>
#include <stdio.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void)env;
    (void)category;
    va_start(args, message);
    fprintf(stderr, "[%d] %s: ", (int)status, name);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

#endif /* EME_HOST_LOGGER_H */
