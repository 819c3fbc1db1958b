/* puck_batch.c: many shots, each flown on its own by puck_fly, on every processor (pthreads).
 * Shots are independent, so the results do not depend on the number of threads or their schedule. */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 200809L
#endif
#include "puck_core.h"

#include <stddef.h>

#if defined(_WIN32)
#define PUCK_NO_THREADS 1
#else
#include <pthread.h>
#include <unistd.h>
#endif

#define BLOCK 8 /* shots a worker takes at a time */

typedef struct {
    const puck_params *p;
    const puck_stop *stop;
    const double *y0;
    long n;
    double *t_out, *y_out;
    int *stopped_by, *status;
    long next;
#ifndef PUCK_NO_THREADS
    pthread_mutex_t lock;
#endif
} batch_job;

static void fly_range(batch_job *job, long i0, long i1)
{
    long i;
    int k;
    for (i = i0; i < i1; ++i) {
        puck_result r;
        int rc = puck_fly(job->p, job->y0 + PUCK_NSTATE * i, 0.0, job->stop, &r);
        job->t_out[i] = r.t;
        for (k = 0; k < PUCK_NSTATE; ++k) job->y_out[PUCK_NSTATE * i + k] = r.y[k];
        job->stopped_by[i] = r.stopped_by;
        job->status[i] = rc;
    }
}

#ifndef PUCK_NO_THREADS
static void *worker(void *arg)
{
    batch_job *job = (batch_job *)arg;
    for (;;) {
        long i0, i1;
        pthread_mutex_lock(&job->lock);
        i0 = job->next;
        job->next = i0 + BLOCK < job->n ? i0 + BLOCK : job->n;
        i1 = job->next;
        pthread_mutex_unlock(&job->lock);
        if (i0 >= i1) break;
        fly_range(job, i0, i1);
    }
    return NULL;
}
#endif

int puck_fly_batch(const puck_params *p, long n, const double *y0, const puck_stop *stop, int n_threads,
                   double *t_out, double *y_out, int *stopped_by, int *status)
{
    batch_job job;
    puck_stop s;
    long i;
    if (!p || !y0 || !stop || !t_out || !y_out || !stopped_by || !status || n < 0) return PUCK_ERR_ARGUMENT;
    s = *stop;
    s.record = NULL;
    s.record_capacity = 0;
    job.p = p;
    job.stop = &s;
    job.y0 = y0;
    job.n = n;
    job.t_out = t_out;
    job.y_out = y_out;
    job.stopped_by = stopped_by;
    job.status = status;
    job.next = 0;
#ifdef PUCK_NO_THREADS
    (void)n_threads;
    fly_range(&job, 0, n);
#else
    if (n_threads <= 0) {
        long cpus = sysconf(_SC_NPROCESSORS_ONLN);
        n_threads = cpus > 0 ? (int)cpus : 1;
    }
    if (n_threads > 256) n_threads = 256;
    if ((long)n_threads > (n + BLOCK - 1) / BLOCK) n_threads = (int)((n + BLOCK - 1) / BLOCK);
    if (n_threads <= 1) {
        fly_range(&job, 0, n);
    } else {
        pthread_t tid[256];
        int started = 0, t;
        pthread_mutex_init(&job.lock, NULL);
        for (t = 0; t < n_threads - 1; ++t) {
            if (pthread_create(&tid[t], NULL, worker, &job) != 0) break;
            ++started;
        }
        worker(&job); /* this thread works too */
        for (t = 0; t < started; ++t) pthread_join(tid[t], NULL);
        pthread_mutex_destroy(&job.lock);
    }
#endif
    for (i = 0; i < n; ++i)
        if (status[i] != PUCK_OK) return status[i];
    return PUCK_OK;
}
