//! The time series written on a thread of its own while the solver runs.
//!
//! Formatting a row (38 numbers in their shortest round-trip form) costs about as much as
//! computing it: in `motodyn run --preset paper-icem --no-plots`, 15 M of the process's 35 M
//! instructions were the CSV (callgrind, docs/performance.md). On a second core the two overlap.
//! The rows go over a bounded channel in batches, so memory stays bounded however long the run;
//! when the channel is full the solver's thread formats the batch itself instead of waiting,
//! and sends its text, so neither core idles while rows wait. The bytes written are those of
//! [`TimeSeriesWriter`] itself, row for row, in order.

use motodyn::output::{RowText, TimeSeriesWriter};
use motodyn::simulate::Sample;
use std::io::{self, Write};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;

/// Rows per batch sent to the writing thread.
const BATCH: usize = 64;
/// Batches in flight at most (beyond that the solver's thread formats the next batch itself):
/// 2 × 64 rows of about 0.5 kB. Few, so that little is left to the writing thread alone when
/// the run ends (with 8, and the solver waiting, a quarter of a 2001-row run was).
const IN_FLIGHT: usize = 2;

/// What goes to the writing thread: rows to format, or rows the sender formatted.
enum Batch {
    Rows(Vec<Sample>),
    Text(Vec<u8>),
}

/// A [`TimeSeriesWriter`] on its own thread. The thread returns at its first write error,
/// dropping its end of the channel: that is how the sender learns of the failure.
pub struct CsvThread<W: Write + Send + 'static> {
    batch: Vec<Sample>,
    to_writer: SyncSender<Batch>,
    spare: Receiver<Vec<Sample>>,
    /// The sender's own formatter, for the batches the channel has no room for.
    rows: RowText,
    /// How many batches the sender formatted itself.
    formatted_here: usize,
    handle: JoinHandle<io::Result<W>>,
}

impl<W: Write + Send + 'static> CsvThread<W> {
    /// Start the thread; `writer` has written its header already.
    pub fn spawn(mut writer: TimeSeriesWriter<W>) -> io::Result<Self> {
        let rows_text = writer.row_text();
        let (to_writer, rows) = sync_channel::<Batch>(IN_FLIGHT);
        // emptied batches come back, so the run allocates IN_FLIGHT + 2 of them in all
        let (give_back, spare) = sync_channel::<Vec<Sample>>(IN_FLIGHT + 2);
        let handle =
            std::thread::Builder::new()
                .name("csv".into())
                .spawn(move || -> io::Result<W> {
                    for batch in rows {
                        match batch {
                            Batch::Rows(mut batch) => {
                                for s in &batch {
                                    writer.write(s)?;
                                }
                                batch.clear();
                                let _ = give_back.try_send(batch);
                            }
                            Batch::Text(text) => writer.write_text(&text)?,
                        }
                    }
                    writer.finish()
                })?;
        Ok(Self {
            batch: Vec::with_capacity(BATCH),
            to_writer,
            spare,
            rows: rows_text,
            formatted_here: 0,
            handle,
        })
    }

    /// Queue one row. `Err` once the writing thread has failed (a full disk): the caller
    /// stops the run; [`finish`](Self::finish) returns the error itself.
    pub fn write(&mut self, s: &Sample) -> Result<(), WriteFailed> {
        self.batch.push(*s);
        if self.batch.len() >= BATCH {
            self.send()?;
        }
        Ok(())
    }

    fn send(&mut self) -> Result<(), WriteFailed> {
        if self.batch.is_empty() {
            return Ok(());
        }
        let next = self
            .spare
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH));
        let full = std::mem::replace(&mut self.batch, next);
        // the receiver is gone only when the thread returned, i.e. failed
        match self.to_writer.try_send(Batch::Rows(full)) {
            Ok(()) => Ok(()),
            Err(TrySendError::Disconnected(_)) => Err(WriteFailed),
            Err(TrySendError::Full(batch)) => {
                // the writing thread is behind: format this batch here, where the solver
                // would otherwise wait, and queue its text in its turn
                let batch = match batch {
                    Batch::Rows(full) => {
                        let mut text = Vec::with_capacity(full.len() * 512);
                        for s in &full {
                            self.rows.push(&mut text, s);
                        }
                        self.formatted_here += 1;
                        Batch::Text(text)
                    }
                    text => text,
                };
                self.to_writer.send(batch).map_err(|_| WriteFailed)
            }
        }
    }

    /// Write the rows still queued, flush, and return the inner writer or the first error.
    pub fn finish(mut self) -> io::Result<W> {
        let _ = self.send();
        let Self {
            to_writer, handle, ..
        } = self;
        // the channel closes: the thread writes what is queued, flushes and returns
        drop(to_writer);
        handle
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the CSV writing thread panicked")))
    }
}

/// The writing thread has failed; its error comes from [`CsvThread::finish`].
#[derive(Debug)]
pub struct WriteFailed;

#[cfg(test)]
mod tests {
    use super::*;
    use motodyn::simulate::{simulate_streaming_until, RunOptions};
    use motodyn::vehicle::PowertrainKind;

    fn rows(n: usize) -> Vec<Sample> {
        let p = motodyn::presets::preset("paper-icem", "dry").unwrap();
        let v = motodyn::vehicle::Vehicle::new(&p).unwrap();
        let opts = RunOptions {
            duration_s: 0.01 * (n - 1) as f64,
            ..RunOptions::default()
        };
        let mut out = Vec::new();
        simulate_streaming_until(&v, &opts, |s| {
            out.push(*s);
            true
        })
        .unwrap();
        assert_eq!(out.len(), n);
        out
    }

    /// The bytes of `rows` written by the writer itself, on this thread.
    fn direct(rows: &[Sample]) -> Vec<u8> {
        let mut w = TimeSeriesWriter::new(PowertrainKind::Icem, Vec::new()).unwrap();
        for s in rows {
            w.write(s).unwrap();
        }
        w.finish().unwrap()
    }

    #[test]
    fn the_thread_writes_the_bytes_of_the_writer_itself() {
        // more than one batch and a partial last one
        let rows = rows(3 * BATCH + 17);
        let direct = direct(&rows);
        let w = TimeSeriesWriter::new(PowertrainKind::Icem, Vec::new()).unwrap();
        let mut threaded = CsvThread::spawn(w).unwrap();
        for s in &rows {
            threaded.write(s).unwrap();
        }
        let threaded = threaded.finish().unwrap();
        assert_eq!(threaded.len(), direct.len());
        assert!(threaded == direct);
        assert_eq!(
            threaded.iter().filter(|&&b| b == b'\n').count(),
            rows.len() + 1
        );
    }

    /// A writer whose first write takes 50 ms (a slow disk), so that the channel fills.
    struct Slow {
        out: Vec<u8>,
        slept: bool,
    }
    impl Write for Slow {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            if !self.slept {
                std::thread::sleep(std::time::Duration::from_millis(50));
                self.slept = true;
            }
            self.out.extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn batches_the_sender_formats_while_the_thread_is_behind_keep_their_place() {
        // the writing thread stalls at its first 64 KiB (about 140 rows) while the rest
        // arrives: the sender formats the batches the channel has no room for, and the file
        // is still the writer's own bytes, row for row, in order
        let rows = rows(12 * BATCH + 5);
        let direct = direct(&rows);
        let slow = Slow {
            out: Vec::new(),
            slept: false,
        };
        let w = TimeSeriesWriter::new(PowertrainKind::Icem, slow).unwrap();
        let mut threaded = CsvThread::spawn(w).unwrap();
        for s in &rows {
            threaded.write(s).unwrap();
        }
        let here = threaded.formatted_here;
        let threaded = threaded.finish().unwrap().out;
        assert!(here > 0, "the sender formatted no batch");
        assert!(here < 12, "{here}");
        assert!(threaded == direct, "the rows differ from the writer's own");
    }

    /// Accepts `limit` bytes, then fails as a full disk does.
    struct Full {
        left: usize,
    }
    impl Write for Full {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            if b.len() > self.left {
                return Err(io::Error::from_raw_os_error(28)); // ENOSPC
            }
            self.left -= b.len();
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_write_error_stops_the_rows_and_is_returned() {
        let rows = rows(40 * BATCH);
        // the row at which the writer itself fails, written directly
        let mut direct =
            TimeSeriesWriter::new(PowertrainKind::Icem, Full { left: 100_000 }).unwrap();
        let fails_at = rows.iter().position(|s| direct.write(s).is_err()).unwrap();
        let w = TimeSeriesWriter::new(PowertrainKind::Icem, Full { left: 100_000 }).unwrap();
        let mut threaded = CsvThread::spawn(w).unwrap();
        let mut accepted = 0;
        for s in &rows {
            if threaded.write(s).is_err() {
                break;
            }
            accepted += 1;
        }
        // the run goes on past the failing row by at most the rows in flight: the rest of
        // the batch being written, the batches queued, the one the sender has formatted and
        // waits to queue, and the one being filled — and two batches more where the sender
        // formatted some (the machine busy): the writing thread then takes a batch's text at
        // once, so its buffer spills (at 64 KiB) up to a batch later each time, and the
        // spill that fails comes later (measured on a loaded 2-core machine: the writer failing
        // at row 284, 575 rows accepted)
        assert!(accepted > fails_at, "{accepted} {fails_at}");
        assert!(
            accepted <= fails_at + (IN_FLIGHT + 5) * BATCH,
            "{accepted} rows accepted, the writer fails at {fails_at}"
        );
        match threaded.finish() {
            Ok(_) => panic!("a full disk must fail the CSV"),
            Err(e) => assert_eq!(e.raw_os_error(), Some(28), "{e}"),
        }
    }
}
