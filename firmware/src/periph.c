/*
 * periph.c: the ATmega2560 hardware of the board (Arduino Mega 2560 pin numbers in brackets).
 *
 *   encoder 0 A/B   PE4/INT4 [D2],  PE5/INT5 [D3]      any-edge interrupts, x4 decoding
 *   encoder 1 A/B   PD0/INT0 [D21], PD1/INT1 [D20]
 *   encoder 2 A/B   PD2/INT2 [D19], PD3/INT3 [D18]
 *   current 0..2    ADC0..ADC2 [A0..A2]                 ACS712 outputs, AVcc reference
 *   PWM 0..2        PH3/OC4A [D6], PH4/OC4B [D7], PH5/OC4C [D8]   Timer4, 20.9 kHz
 *   direction 0..2  PA0/PA1 [D22/D23], PA2/PA3 [D24/D25], PA4/PA5 [D26/D27]   IN_A/IN_B
 *   tick scope pin  PA7 [D29]                           high while the 1 kHz tick runs
 *   status LED      PB7 [D13]                           the Mega's on-board "L" LED
 *   link            UART0 PE0/PE1 [D0/D1]               1 Mbaud, U2X (the USB bridge)
 *   1 kHz tick      Timer3 compare A (CTC), no pin
 *
 * Interrupts are short and bounded: the encoder, ADC and UART handlers each move a few bytes;
 * the tick samples its inputs with interrupts off (a few dozen cycles), then runs the control
 * step with interrupts enabled so that encoder edges and UART bytes are never held up by it.
 */
#include "periph.h"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/pgmspace.h>

#include "board.h"

/* ---- PWM: Timer4, fast PWM with TOP = ICR4 ------------------------------------------------- */
/* TOP + 1 = 3·255 clocks: 16 MHz / 765 = 20.92 kHz, and OCR = 3·|pwm| − 1 gives a duty of exactly
 * |pwm|/255 (fast PWM is high for OCR + 1 clocks of TOP + 1). PWM 0 disconnects the output. */
#define PWM_STEP 3u
#define PWM_TOP (PWM_STEP * 255u - 1u)
#define DIR_MASK 0x3Fu     /* PA0..PA5 */
#define TICK_PIN _BV(PA7)
#define LED_PIN _BV(PB7)

/* ---- Encoders ------------------------------------------------------------------------------ */
/* State s = A | B << 1 of one encoder; counting up runs s = 0, 1, 3, 2, 0 (A leads B).
 * QDEC[old << 2 | new]: +1, -1, 0 (no change), or ERR (both channels changed: a step was lost). */
#define ERR 2
static const int8_t QDEC[16] PROGMEM = {
    0, 1, -1, ERR,
    -1, 0, ERR, 1,
    1, ERR, 0, -1,
    ERR, -1, 1, 0,
};

static volatile int32_t enc_count[3];
static volatile uint8_t enc_state[3];
static volatile uint8_t enc_errors;

static inline __attribute__((always_inline)) void enc_step(uint8_t j, uint8_t s)
{
    int8_t d = (int8_t)pgm_read_byte(&QDEC[(uint8_t)(enc_state[j] << 2) | s]);
    enc_state[j] = s;
    if (d == ERR) {
        enc_errors |= (uint8_t)(1u << j);
    } else {
        enc_count[j] += d;
    }
}

ISR(INT4_vect)
{
    enc_step(0, (uint8_t)((PINE >> 4) & 3u));
}
ISR(INT5_vect, ISR_ALIASOF(INT4_vect));

ISR(INT0_vect)
{
    enc_step(1, (uint8_t)(PIND & 3u));
}
ISR(INT1_vect, ISR_ALIASOF(INT0_vect));

ISR(INT2_vect)
{
    enc_step(2, (uint8_t)((PIND >> 2) & 3u));
}
ISR(INT3_vect, ISR_ALIASOF(INT2_vect));

/* Each count set with interrupts off for its own few cycles (its handler must not run halfway
 * through the four bytes), not the three together: the encoders' handlers wait for no more. */
void periph_set_counts(const int32_t counts[3], uint8_t mask)
{
    for (uint8_t j = 0; j < 3; j++) {
        if (mask & (1u << j)) {
            int32_t c = counts[j];
            uint8_t sreg = SREG;
            cli();
            enc_count[j] = c;
            SREG = sreg;
        }
    }
}

/* ---- ADC: the three channels converted in turn, continuously --------------------------------- */
/* Prescaler 128: 125 kHz ADC clock, 13 clocks (104 µs) a conversion, so each channel is at most
 * 312 µs old when the tick reads it. */
#define ADC_REF _BV(REFS0) /* AVcc */
static volatile uint16_t adc_value[3];
static volatile uint8_t adc_channel;
static volatile uint8_t adc_seen;

ISR(ADC_vect)
{
    uint8_t ch = adc_channel;
    adc_value[ch] = ADC;
    adc_seen |= (uint8_t)(1u << ch);
    ch = ch == 2u ? 0u : (uint8_t)(ch + 1u);
    adc_channel = ch;
    ADMUX = (uint8_t)(ADC_REF | ch);
    ADCSRA |= _BV(ADSC);
}

/* ---- UART0 --------------------------------------------------------------------------------- */
/* Receiving: the interrupt puts each byte in a 256-byte ring (an 8-bit index wraps by itself) and
 * counts the frames it completes (0x00 delimiters); the main loop takes whole frames out, so that
 * a byte costs a store here and a copy there rather than a call into the receiver. 256 bytes hold
 * 2.5 ms of a 1 Mbaud stream (32 Heartbeats, 7 Setpoints) while the main loop is busy. A byte
 * that finds the ring full is lost (fault RX_OVERRUN, as for one the UART itself lost). */
#define TX_SIZE 128u
static volatile uint8_t rx_ring[256];
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t rx_frames;  /* delimiters in the ring */
static volatile uint8_t rx_junk;    /* partial frames dropped for filling the whole ring */
static volatile uint8_t rx_overrun;
volatile uint8_t periph_rx_due;     /* a frame waits (rx_frames != 0) */
static volatile uint8_t tx_buf[TX_SIZE];
static volatile uint8_t tx_head, tx_tail;

ISR(USART0_RX_vect)
{
    uint8_t status = UCSR0A;
    uint8_t b = UDR0;
    if (status & _BV(DOR0)) {
        rx_overrun = 1;
    }
    uint8_t h = rx_head;
    uint8_t next = (uint8_t)(h + 1u);
    if (next == rx_tail) {
        if (rx_frames) {
            rx_overrun = 1; /* whole frames wait: this byte is lost */
            return;
        }
        /* 255 bytes without a delimiter: no frame of any version, just noise. Drop it and count
         * it (the rest of it, up to its delimiter, then fails its CRC). */
        rx_tail = h;
        rx_junk++;
        periph_rx_due = 1;
    }
    rx_ring[h] = b;
    rx_head = next;
    if (b == 0x00) {
        rx_frames++;
        periph_rx_due = 1;
    }
}

ISR(USART0_UDRE_vect)
{
    uint8_t t = tx_tail;
    if (t == tx_head) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
        return;
    }
    UDR0 = tx_buf[t];
    tx_tail = (uint8_t)((t + 1u) & (TX_SIZE - 1u));
}

uint8_t periph_uart_frame(uint8_t *buf, uint8_t cap, uint8_t *oversize)
{
    uint8_t sreg = SREG;
    cli();
    *oversize = rx_junk;
    rx_junk = 0;
    if (!rx_frames) {
        periph_rx_due = 0;
    }
    SREG = sreg;
    if (!rx_frames) {
        return 0;
    }
    /* Copy out to the delimiter (a frame is complete: it is there). */
    uint8_t t = rx_tail, n = 0, b;
    while ((b = rx_ring[t]) != 0x00) {
        if (n < cap) {
            buf[n] = b;
        }
        n++;
        t++;
        if (n == 0) {
            n = 255; /* longer than anything a receiver takes: keep it oversize */
        }
    }
    rx_tail = (uint8_t)(t + 1u);
    sreg = SREG;
    cli();
    rx_frames--;
    periph_rx_due = (uint8_t)(rx_frames != 0);
    SREG = sreg;
    if (n > cap) {
        (*oversize)++;
        return 0;
    }
    return n; /* 0: an empty frame (0x00 0x00), nothing */
}

uint8_t periph_uart_pending(void)
{
    return periph_rx_due;
}

uint8_t periph_uart_write(const uint8_t *bytes, uint8_t len, uint8_t must)
{
    if (len >= TX_SIZE) {
        return 0;
    }
    for (;;) {
        uint8_t free = (uint8_t)((tx_tail - tx_head - 1u) & (TX_SIZE - 1u));
        if (free >= len) {
            break;
        }
        if (!must) {
            return 0;
        }
        /* The UART drains a byte every 10 µs at 1 Mbaud (87 µs at 115 200): a short wait. */
    }
    uint8_t h = tx_head;
    for (uint8_t i = 0; i < len; i++) {
        tx_buf[h] = bytes[i];
        h = (uint8_t)((h + 1u) & (TX_SIZE - 1u));
    }
    tx_head = h;
    UCSR0B |= _BV(UDRIE0);
    return 1;
}

/* ---- PWM output ---------------------------------------------------------------------------- */

/* One bridge: its duty and its two direction bits (IN_A = bit 2j, IN_B = bit 2j + 1). */
#define BRIDGE(p, ocr, com_bit, shift)                                \
    do {                                                              \
        if ((p) > 0) {                                                \
            ocr = (uint16_t)(PWM_STEP * (uint16_t)(p) - 1u);          \
            com |= _BV(com_bit);                                      \
            dir |= (uint8_t)(1u << (shift));                          \
        } else if ((p) < 0) {                                         \
            ocr = (uint16_t)(PWM_STEP * (uint16_t)(-(p)) - 1u);       \
            com |= _BV(com_bit);                                      \
            dir |= (uint8_t)(2u << (shift));                          \
        }                                                             \
    } while (0)

static void pwm_write(const int16_t pwm[3])
{
    uint8_t com = 0, dir = 0;
    BRIDGE(pwm[0], OCR4A, COM4A1, 0);
    BRIDGE(pwm[1], OCR4B, COM4B1, 2);
    BRIDGE(pwm[2], OCR4C, COM4C1, 4);
    /* The duties, then the outputs, then the directions: a reversal runs the new duty in the old
     * direction for two instructions (and OCR4x only takes effect at the next PWM period). */
    TCCR4A = (uint8_t)(_BV(WGM41) | com);
    PORTA = (uint8_t)((PORTA & (uint8_t)~DIR_MASK) | dir);
}

void periph_pwm_off(void)
{
    TCCR4A = _BV(WGM41);
    PORTA &= (uint8_t)~DIR_MASK;
}

/* ---- The 1 kHz tick ----------------------------------------------------------------------- */

static volatile uint32_t tick_ms;
static volatile uint8_t loop_overrun;

uint32_t periph_time_us(void)
{
    uint8_t sreg = SREG;
    cli();
    uint32_t ms = tick_ms;
    uint16_t t = TCNT3;
    if ((TIFR3 & _BV(OCF3A)) && t < 1000u) {
        ms++; /* the counter has wrapped; its tick is pending */
    }
    SREG = sreg;
    return ms * 1000u + (t >> 1);
}

/* TIMSK3 holds nothing but OCIE3A, so plain stores (one instruction each) set and clear it:
 * no read-modify-write for the tick to interrupt. The tick itself masks OCIE3A while it runs,
 * and the main loop only runs between ticks. The barriers keep the compiler from moving the
 * section's memory accesses across the mask. */
void periph_tick_hold(void)
{
    TIMSK3 = 0;
    __asm__ __volatile__("" ::: "memory");
}

void periph_tick_release(void)
{
    __asm__ __volatile__("" ::: "memory");
    TIMSK3 = _BV(OCIE3A);
}

ISR(TIMER3_COMPA_vect)
{
    PORTA |= TICK_PIN;
    /* No re-entry: a tick that outlasts its period is an overrun, not a nested tick. */
    TIMSK3 &= (uint8_t)~_BV(OCIE3A);
    /* The inputs, sampled together with interrupts still off. */
    board_in.counts[0] = enc_count[0];
    board_in.counts[1] = enc_count[1];
    board_in.counts[2] = enc_count[2];
    board_in.adc[0] = adc_value[0];
    board_in.adc[1] = adc_value[1];
    board_in.adc[2] = adc_value[2];
    board_in.adc_valid = (uint8_t)(adc_seen == 7u);
    board_in.encoder_errors = enc_errors;
    enc_errors = 0;
    board_in.rx_overrun = rx_overrun;
    rx_overrun = 0;
    board_in.loop_overrun = loop_overrun;
    loop_overrun = 0;
    tick_ms++;
    sei();

    uint8_t led = board_tick();
    pwm_write(board_pwm);
    if (led) {
        PORTB |= LED_PIN;
    } else {
        PORTB &= (uint8_t)~LED_PIN;
    }

    cli();
    if (TIFR3 & _BV(OCF3A)) {
        loop_overrun = 1;
    }
    TIMSK3 |= _BV(OCIE3A);
    PORTA &= (uint8_t)~TICK_PIN;
}

/* ---- Set-up -------------------------------------------------------------------------------- */

void periph_init(void)
{
    /* Bridges off before anything else: direction pins and PWM pins driven low. */
    PORTA = 0;
    DDRA = (uint8_t)(DIR_MASK | TICK_PIN);
    PORTH &= (uint8_t)~(_BV(PH3) | _BV(PH4) | _BV(PH5));
    DDRH |= (uint8_t)(_BV(PH3) | _BV(PH4) | _BV(PH5));
    DDRB |= LED_PIN;

    /* Timer4: mode 14 (fast PWM, TOP = ICR4), no prescaler, outputs disconnected until used.
     * The mode first, then TOP and the compare values, then the clock. */
    TCCR4A = _BV(WGM41);
    TCCR4B = (uint8_t)(_BV(WGM43) | _BV(WGM42));
    ICR4 = PWM_TOP;
    TCCR4B |= _BV(CS40);

    /* Timer3: CTC at 1 kHz: 16 MHz / 8 / 2000 (TOP set once it runs, then a clean first
     * period). */
    TCCR3A = 0;
    TCCR3B = (uint8_t)(_BV(WGM32) | _BV(CS31));
    OCR3A = 1999u;
    TCNT3 = 0;
    TIFR3 = _BV(OCF3A);
    TIMSK3 = _BV(OCIE3A);

    /* Encoders: inputs with pull-ups (open-collector encoders need them), any-edge interrupts. */
    DDRD &= (uint8_t)~0x0Fu;
    PORTD |= 0x0Fu;
    DDRE &= (uint8_t)~(_BV(PE4) | _BV(PE5));
    PORTE |= (uint8_t)(_BV(PE4) | _BV(PE5));
    enc_state[0] = (uint8_t)((PINE >> 4) & 3u);
    enc_state[1] = (uint8_t)(PIND & 3u);
    enc_state[2] = (uint8_t)((PIND >> 2) & 3u);
    EICRA = (uint8_t)(_BV(ISC00) | _BV(ISC10) | _BV(ISC20) | _BV(ISC30));
    EICRB = (uint8_t)(_BV(ISC40) | _BV(ISC50));
    EIFR = 0x3Fu;
    EIMSK = 0x3Fu;

    /* ADC: AVcc reference, channel 0 first, prescaler 128, interrupt per conversion. */
    DIDR0 = 0x07u;
    ADCSRB = 0;
    ADMUX = ADC_REF;
    ADCSRA = (uint8_t)(_BV(ADEN) | _BV(ADIE) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0) | _BV(ADSC));

    /* UART0: 1 000 000 baud with U2X (UBRR 1: 0.0% error at 16 MHz), 8N1. */
    UBRR0 = 1u;
    UCSR0A = _BV(U2X0);
    UCSR0C = (uint8_t)(_BV(UCSZ01) | _BV(UCSZ00));
    UCSR0B = (uint8_t)(_BV(RXCIE0) | _BV(RXEN0) | _BV(TXEN0));
}
