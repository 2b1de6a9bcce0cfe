/*
 * shim.c: the few things delta-hil needs from simavr, behind an opaque handle, so that simavr's
 * large and version-bound structs (avr_t, elf_firmware_t) never cross into Rust: load an ELF into
 * an atmega2560, run it to a cycle, drive and read pins, feed the ADC in millivolts, move UART0
 * bytes in and out, write the EEPROM, read a data-space byte, and time interrupt vectors.
 *
 * Built by hil/build.rs with the cc crate, only where simavr's headers and library are installed.
 */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <avr_adc.h>
#include <avr_eeprom.h>
#include <avr_extint.h>
#include <avr_ioport.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_interrupts.h>
#include <sim_irq.h>

#define OUT_SIZE 8192u /* bytes the firmware sent, not yet taken (a power of two) */
#define MAX_WATCHED 10u
#define PAINT 0xC5u
#define RAM_START 0x200u
#define HIST_BINS 256u
#define HIST_WIDTH 64u

/* Timing of one interrupt vector, from simavr's per-vector "pending" and "running" signals and
 * the global "running" signal (which vector is on top of the nesting stack). */
typedef struct {
    struct hil_avr *h;
    uint8_t vector;
    uint64_t count;         /* completed runs */
    uint64_t pending_at;    /* when its flag was raised (0: not pending) */
    uint64_t entered_at;    /* when it was entered */
    uint64_t own;           /* cycles it was on top this run */
    uint64_t max_inclusive; /* entry to RETI, nested interrupts included */
    uint64_t max_own;       /* entry to RETI, nested interrupts excluded */
    uint64_t max_response;  /* flag raised to RETI: latency, nesting and body */
    uint64_t total_own;
    uint64_t max_latency;   /* flag raised to entry: what the handler waited for */
    uint8_t running;        /* between entry and RETI */
    uint32_t hist[HIST_BINS]; /* runs by own cycles, HIST_WIDTH cycles a bin (the last: beyond) */
} watch_t;

typedef struct {
    uint64_t count, max_inclusive, max_own, max_response, total_own, max_latency;
} hil_isr_stats;

typedef struct hil_avr hil_avr;
void hil_avr_free(hil_avr *h);

struct hil_avr {
    avr_t *avr;
    elf_firmware_t fw;
    avr_irq_t *uart_in;
    uint8_t xoff;
    uint8_t out[OUT_SIZE];
    uint32_t out_head, out_tail;
    uint64_t out_lost;
    watch_t watch[MAX_WATCHED];
    uint8_t watched;
    uint64_t *profile;    /* cycles per flash word, when profiling */
    uint64_t slept;       /* cycles the core spent asleep (SLEEP until an interrupt) */
    uint8_t top;          /* the vector running now (0: none) */
    uint64_t top_since;   /* since when */
    uint64_t cli_since;   /* the main loop has had interrupts off since (0: it has not) */
    uint32_t cli_pc;      /* where that began (a byte address) */
    uint64_t max_cli;     /* the main loop's longest stretch with interrupts off, cycles */
    uint32_t max_cli_pc;  /* where it began */
    uint8_t booted;       /* the firmware has enabled interrupts once (its set-up is done) */
    avr_int_vector_t *level[MAX_WATCHED]; /* vectors requested by flag and enable (see below) */
    uint8_t levels;
    uint8_t driven_mask[26], driven_value[26]; /* input pins the harness drives, by port */
};

static void quiet_logger(avr_t *avr, const int level, const char *format, va_list ap)
{
    (void)avr;
    if (level <= LOG_WARNING) {
        fputs("simavr: ", stderr);
        vfprintf(stderr, format, ap);
    }
}

/* simavr's own sleep callback usleeps to keep a sleeping AVR in real time; the harness paces
 * itself, so a sleeping AVR just skips ahead (simavr then adds 1 + how_long cycles), and the
 * skip is counted as time asleep. avr->custom.data (simavr calls custom.init only at avr_init,
 * before it is set) holds the handle. */
static void no_sleep(avr_t *avr, avr_cycle_count_t how_long)
{
    hil_avr *h = avr->custom.data;
    if (h) {
        h->slept += 1u + how_long;
    }
}

static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    hil_avr *h = param;
    if (h->out_head - h->out_tail >= OUT_SIZE) {
        h->out_lost++;
        return;
    }
    h->out[h->out_head++ & (OUT_SIZE - 1u)] = (uint8_t)value;
}

static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    ((hil_avr *)param)->xoff = (uint8_t)(value != 0);
}

static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    if (value) {
        ((hil_avr *)param)->xoff = 0;
    }
}

static watch_t *watched(hil_avr *h, uint8_t vector)
{
    for (uint8_t i = 0; i < h->watched; i++) {
        if (h->watch[i].vector == vector) {
            return &h->watch[i];
        }
    }
    return NULL;
}

/* The global running signal: the vector now on top of the stack of running interrupts, 0 when
 * none. The time since the last change belongs to the vector that was on top. */
static void on_running_any(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    hil_avr *h = param;
    uint64_t now = h->avr->cycle;
    watch_t *w = watched(h, h->top);
    if (w) {
        w->own += now - h->top_since;
    }
    h->top = (uint8_t)value;
    h->top_since = now;
}

static void on_vector_pending(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    watch_t *w = param;
    if (!w->h->booted) {
        /* Flags that rise during the firmware's set-up (interrupts still off, their modes
         * being chosen) say nothing about how long a handler waits once it runs. */
        return;
    }
    if (value && !w->pending_at) {
        w->pending_at = w->h->avr->cycle;
    } else if (!value && !w->running) {
        /* Its flag cleared without its handler running (written off, as the firmware's set-up
         * does, or raised while masked): the next run waits from its next flag. */
        w->pending_at = 0;
    }
}

static void on_vector_running(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    watch_t *w = param;
    hil_avr *h = w->h;
    uint64_t now = h->avr->cycle;
    if (value) {
        w->running = 1;
        w->entered_at = now;
        w->own = 0;
        if (!w->pending_at) {
            w->pending_at = now;
        }
        if (now - w->pending_at > w->max_latency) {
            w->max_latency = now - w->pending_at;
        }
        return;
    }
    w->running = 0;
    /* RETI: the global signal has not moved yet; count the last stretch on top. */
    if (h->top == w->vector) {
        w->own += now - h->top_since;
        h->top_since = now;
    }
    uint64_t inclusive = now - w->entered_at;
    uint64_t response = now - w->pending_at;
    if (inclusive > w->max_inclusive) {
        w->max_inclusive = inclusive;
    }
    if (w->own > w->max_own) {
        w->max_own = w->own;
    }
    if (response > w->max_response) {
        w->max_response = response;
    }
    w->total_own += w->own;
    uint64_t bin = w->own / HIST_WIDTH;
    w->hist[bin < HIST_BINS ? bin : HIST_BINS - 1u]++;
    w->own = 0;
    w->pending_at = 0;
    w->count++;
}

hil_avr *hil_avr_new(const char *elf_path, const char *mcu, uint32_t frequency, char *err,
                     size_t err_len)
{
    avr_global_logger_set(quiet_logger);
    hil_avr *h = calloc(1, sizeof *h);
    if (!h) {
        snprintf(err, err_len, "out of memory");
        return NULL;
    }
    if (elf_read_firmware(elf_path, &h->fw) != 0) {
        snprintf(err, err_len, "cannot read the ELF %s", elf_path);
        free(h);
        return NULL;
    }
    h->avr = avr_make_mcu_by_name(mcu);
    if (!h->avr) {
        snprintf(err, err_len, "simavr does not know the MCU %s", mcu);
        free(h);
        return NULL;
    }
    if (avr_init(h->avr) != 0) {
        snprintf(err, err_len, "simavr cannot initialise the %s", mcu);
        free(h);
        return NULL;
    }
    h->fw.frequency = frequency;
    avr_load_firmware(h->avr, &h->fw);
    avr_t *avr = h->avr;
    avr->frequency = frequency;
    avr->log = LOG_WARNING;
    avr->vcc = avr->avcc = avr->aref = 5000;
    avr->sleep = no_sleep;
    avr->custom.data = h;
    /* Let simavr run instructions back to back up to the next cycle timer (it stops there and at
     * every interrupt): the same simulated cycles, fewer calls. */
    avr->run_cycle_limit = 4096;
    /* simavr's "strict" low-level triggering of INT0-INT7 (on by default) starts a poll when a
     * pin goes low in level mode (the reset mode, before the firmware sets any-edge) that
     * raises the interrupt every cycle for as long as the pin stays low, whatever mode the
     * firmware sets meanwhile: an encoder channel resting low kept its handler running
     * back to back (the simulation some 70 times slower). The firmware uses edges only. */
    for (uint8_t i = 0; i < 8; i++) {
        avr_extint_set_strict_lvl_trig(avr, i, 0);
    }

    uint32_t flags = 0; /* no stdout echo of UART text, no usleep when polled */
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_irq_t *out = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT);
    h->uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
    avr_irq_t *xon = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON);
    avr_irq_t *xoff = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF);
    if (!out || !h->uart_in || !xon || !xoff) {
        snprintf(err, err_len, "simavr's %s has no UART0", mcu);
        hil_avr_free(h);
        return NULL;
    }
    avr_irq_register_notify(out, on_uart_out, h);
    avr_irq_register_notify(xon, on_xon, h);
    avr_irq_register_notify(xoff, on_xoff, h);
    avr_irq_t *any = avr_get_interrupt_irq(avr, AVR_INT_ANY);
    if (any) {
        avr_irq_register_notify(any + AVR_INT_IRQ_RUNNING, on_running_any, h);
    }

    /* Paint the RAM the C runtime does not initialise, to find the stack's depth later. */
    for (uint32_t a = RAM_START; a <= avr->ramend; a++) {
        avr->data[a] = PAINT;
    }
    return h;
}

void hil_avr_free(hil_avr *h)
{
    if (!h) {
        return;
    }
    free(h->profile);
    if (h->avr) {
        avr_terminate(h->avr);
        free(h->avr);
    }
    free(h);
}

/* The target's timer. It re-arms itself a cycle on rather than expiring: simavr computes how long
 * a sleeping chip may skip from the timers left *after* it has run those that are due, so a timer
 * that expired at the SLEEP instruction that reached it let the chip sleep on to the next one (the
 * next tick, up to 625 cycles past the target), and an encoder edge due at the target reached the
 * pins that late. run_until cancels it once the target is reached. */
static avr_cycle_count_t stop_here(struct avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)when;
    (void)param;
    return avr->cycle + 1;
}

int hil_avr_run_until(hil_avr *h, uint64_t cycle)
{
    avr_t *avr = h->avr;
    if (avr->cycle >= cycle) {
        return 0;
    }
    /* A timer at the target: a sleeping AVR skips ahead to it, not past it. */
    avr_cycle_timer_register(avr, cycle - avr->cycle, stop_here, h);
    int state = avr->state;
    while (avr->cycle < cycle) {
        if (h->profile) {
            uint32_t pc = avr->pc >> 1;
            uint64_t before = avr->cycle;
            state = avr_run(avr);
            if (pc <= avr->flashend / 2u) {
                h->profile[pc] += avr->cycle - before;
            }
        } else {
            state = avr_run(avr);
        }
        /* The main loop's sections with interrupts off (the global flag clear, no handler
         * running), once its set-up is done: each holds every interrupt back, the encoders'
         * included. */
        h->booted |= avr->sreg[S_I];
        if (h->booted && !avr->sreg[S_I] && h->top == 0 && avr->state == cpu_Running) {
            if (!h->cli_since) {
                h->cli_since = avr->cycle;
                h->cli_pc = avr->pc;
            }
        } else if (h->cli_since) {
            if (avr->cycle - h->cli_since > h->max_cli) {
                h->max_cli = avr->cycle - h->cli_since;
                h->max_cli_pc = h->cli_pc;
            }
            h->cli_since = 0;
        }
        /* The chip requests an interrupt while its flag and its enable bit are both set; simavr
         * 1.6 queues one only if it is enabled when the flag rises (and drops a queued one that
         * is masked meanwhile). For the vectors the firmware masks and unmasks, the chip's rule:
         * a flag that rose while masked is served once unmasked. */
        for (uint8_t i = 0; i < h->levels; i++) {
            avr_int_vector_t *v = h->level[i];
            if (!v->pending && avr_regbit_get(avr, v->raised) && avr_regbit_get(avr, v->enable)) {
                avr_raise_interrupt(avr, v);
            }
        }
        if (state == cpu_Done || state == cpu_Crashed) {
            break;
        }
    }
    avr_cycle_timer_cancel(avr, stop_here, h);
    if (state == cpu_Crashed) {
        return 2;
    }
    return state == cpu_Done ? 1 : 0;
}

uint64_t hil_avr_cycle(const hil_avr *h)
{
    return h->avr->cycle;
}

static void redrive(hil_avr *h);

static avr_cycle_count_t redrive_soon(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)avr;
    (void)when;
    redrive(param);
    return 0;
}

static void on_port_write(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)value;
    hil_avr *h = param;
    /* simavr signals the write before it updates the pins: put the levels back once the
     * instruction is done (a cycle timer also ends simavr's run of back-to-back instructions
     * there; a check after each avr_run came 700 cycles late). */
    avr_cycle_timer_register(h->avr, 1, redrive_soon, h);
}

/* The levels the harness drives, put back on their pins. */
static void redrive(hil_avr *h)
{
    for (uint8_t p = 0; p < 26; p++) {
        for (uint8_t pin = 0; pin < 8; pin++) {
            if (h->driven_mask[p] & (1u << pin)) {
                avr_irq_t *irq =
                    avr_io_getirq(h->avr, AVR_IOCTL_IOPORT_GETIRQ((char)('A' + p)), pin);
                avr_raise_irq(irq, (h->driven_value[p] >> pin) & 1u);
            }
        }
    }
}

/* A pin the harness drives keeps its level when the firmware writes its port: simavr 1.6 raises
 * an input pin to 1 at every PORTx write that sets its pull-up bit, as if nothing drove it (its
 * "external" port state would prevent that). So after any write to such a port the harness
 * puts its levels back, before the next instruction.
 * An encoder's output overrides the chip's pull-up, as on the bench: without this, the
 * firmware's set-up (pull-ups on) turned both channels high behind the harness's back, and the
 * first two edges after it changed nothing the firmware could see (two counts lost). */
void hil_avr_pin_in(hil_avr *h, char port, uint8_t pin, uint8_t level)
{
    avr_irq_t *irq = avr_io_getirq(h->avr, AVR_IOCTL_IOPORT_GETIRQ(port), pin);
    if (!irq || port < 'A' || port > 'Z' || pin > 7) {
        return;
    }
    uint8_t p = (uint8_t)(port - 'A');
    uint8_t bit = (uint8_t)(1u << pin);
    if (!h->driven_mask[p]) {
        avr_irq_t *written =
            avr_io_getirq(h->avr, AVR_IOCTL_IOPORT_GETIRQ(port), IOPORT_IRQ_REG_PORT);
        if (written) {
            avr_irq_register_notify(written, on_port_write, h);
        }
    }
    h->driven_mask[p] |= bit;
    h->driven_value[p] = (uint8_t)(level ? h->driven_value[p] | bit : h->driven_value[p] & ~bit);
    avr_raise_irq(irq, level ? 1 : 0);
}

int hil_avr_port(hil_avr *h, char port, uint8_t *out, uint8_t *ddr, uint8_t *pin)
{
    avr_ioport_state_t s;
    if (avr_ioctl(h->avr, AVR_IOCTL_IOPORT_GETSTATE(port), &s) != 0) {
        return -1;
    }
    *out = (uint8_t)s.port;
    *ddr = (uint8_t)s.ddr;
    *pin = (uint8_t)s.pin;
    return 0;
}

uint8_t hil_avr_data(const hil_avr *h, uint16_t addr)
{
    return addr <= h->avr->ramend ? h->avr->data[addr] : 0;
}

void hil_avr_adc_mv(hil_avr *h, uint8_t channel, uint32_t millivolts)
{
    avr_irq_t *irq = avr_io_getirq(h->avr, AVR_IOCTL_ADC_GETIRQ, channel);
    if (irq) {
        avr_raise_irq(irq, millivolts);
    }
}

int hil_avr_uart_in(hil_avr *h, uint8_t byte)
{
    if (h->xoff) {
        return 0;
    }
    avr_raise_irq(h->uart_in, byte);
    return 1;
}

size_t hil_avr_uart_out(hil_avr *h, uint8_t *buf, size_t cap)
{
    size_t n = 0;
    while (n < cap && h->out_tail != h->out_head) {
        buf[n++] = h->out[h->out_tail++ & (OUT_SIZE - 1u)];
    }
    return n;
}

int hil_avr_eeprom_write(hil_avr *h, uint16_t offset, const uint8_t *bytes, uint32_t len)
{
    avr_eeprom_desc_t d = {.ee = (uint8_t *)bytes, .offset = offset, .size = len};
    /* simavr 1.6 answers -1 for a SET that worked: read the EEPROM back to know. */
    avr_ioctl(h->avr, AVR_IOCTL_EEPROM_SET, &d);
    avr_eeprom_desc_t back = {.ee = NULL, .offset = offset, .size = len};
    avr_ioctl(h->avr, AVR_IOCTL_EEPROM_GET, &back);
    if (!back.ee) {
        return -1;
    }
    return memcmp(back.ee, bytes, len) == 0 ? 0 : -1;
}

int hil_avr_watch_isr(hil_avr *h, uint8_t vector)
{
    if (h->watched >= MAX_WATCHED || watched(h, vector)) {
        return -1;
    }
    avr_irq_t *irq = avr_get_interrupt_irq(h->avr, vector);
    if (!irq) {
        return -1;
    }
    watch_t *w = &h->watch[h->watched];
    memset(w, 0, sizeof *w);
    w->h = h;
    w->vector = vector;
    h->watched++;
    avr_irq_register_notify(irq + AVR_INT_IRQ_PENDING, on_vector_pending, w);
    avr_irq_register_notify(irq + AVR_INT_IRQ_RUNNING, on_vector_running, w);
    return 0;
}

int hil_avr_level_vector(hil_avr *h, uint8_t vector)
{
    if (h->levels >= MAX_WATCHED) {
        return -1;
    }
    avr_int_table_p table = &h->avr->interrupts;
    for (uint8_t i = 0; i < table->vector_count; i++) {
        avr_int_vector_t *v = table->vector[i];
        if (v->vector == vector && v->raised.reg && v->enable.reg) {
            h->level[h->levels++] = v;
            return 0;
        }
    }
    return -1;
}

int hil_avr_isr_stats(const hil_avr *h, uint8_t vector, hil_isr_stats *out)
{
    for (uint8_t i = 0; i < h->watched; i++) {
        const watch_t *w = &h->watch[i];
        if (w->vector == vector) {
            out->count = w->count;
            out->max_inclusive = w->max_inclusive;
            out->max_own = w->max_own;
            out->max_response = w->max_response;
            out->total_own = w->total_own;
            out->max_latency = w->max_latency;
            return 0;
        }
    }
    return -1;
}

/* Bytes of RAM below RAMEND the stack has reached: the highest address under which a run of 32
 * painted bytes is found, scanning down from the top. */
uint32_t hil_avr_stack_peak(const hil_avr *h)
{
    const avr_t *avr = h->avr;
    uint32_t run = 0;
    for (uint32_t a = avr->ramend; a >= RAM_START; a--) {
        run = avr->data[a] == PAINT ? run + 1 : 0;
        if (run == 32) {
            return avr->ramend - (a + 31u);
        }
    }
    return avr->ramend - RAM_START + 1u;
}

uint64_t hil_avr_uart_lost(const hil_avr *h)
{
    return h->out_lost;
}

/* Development aid: from now on, count the cycles spent at each instruction (one instruction per
 * step, slower); hil_avr_profile_dump writes "word_address cycles" lines for the nonzero ones. */
int hil_avr_profile_start(hil_avr *h)
{
    if (!h->profile) {
        h->profile = calloc(h->avr->flashend / 2u + 1u, sizeof *h->profile);
    }
    h->avr->run_cycle_limit = 1;
    return h->profile ? 0 : -1;
}

int hil_avr_profile_dump(const hil_avr *h, const char *path)
{
    if (!h->profile) {
        return -1;
    }
    FILE *f = fopen(path, "w");
    if (!f) {
        return -1;
    }
    for (uint32_t i = 0; i <= h->avr->flashend / 2u; i++) {
        if (h->profile[i]) {
            fprintf(f, "%x %llu\n", i * 2u, (unsigned long long)h->profile[i]);
        }
    }
    fclose(f);
    return 0;
}

/* The histogram of a watched vector's own cycles: n bins of 64 cycles from 0 (the last bin holds
 * everything beyond). Returns the bins written. */
size_t hil_avr_isr_histogram(const hil_avr *h, uint8_t vector, uint32_t *out, size_t n)
{
    for (uint8_t i = 0; i < h->watched; i++) {
        const watch_t *w = &h->watch[i];
        if (w->vector == vector) {
            size_t m = n < HIST_BINS ? n : HIST_BINS;
            memcpy(out, w->hist, m * sizeof *out);
            return m;
        }
    }
    return 0;
}

/* Cycles the core has spent asleep since reset. */
uint64_t hil_avr_max_cli(const hil_avr *h, uint32_t *pc)
{
    *pc = h->max_cli_pc;
    return h->max_cli;
}

uint64_t hil_avr_slept(const hil_avr *h)
{
    return h->slept;
}
