//! The interactive view (ratatui): state ([`app`]), update ([`App::on_key`],
//! [`App::on_events`]) and view ([`view::draw`]) kept apart; [`step`] applies inputs to the
//! core and the app and draws, generic over the backend so tests drive it with
//! `TestBackend`. [`interactive`] is the thin driver: the terminal (restored on exit, error
//! and panic), a key-reader thread, the UDP link and the clock.

pub mod app;
pub(crate) mod param_browser;
pub mod snapshot;
pub mod view;

#[cfg(test)]
mod tests;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossterm::event::{self, KeyEvent, KeyEventKind};
use ratatui::Terminal;
use ratatui::backend::Backend;
use tokio::signal::unix::{SignalKind, signal};
use tokio::sync::mpsc;

pub use app::{App, Control};

use crate::cli::session::LinkOpts;
use crate::link::{self, Inbound, Link, Refused};
use crate::model::Gcs;

/// Something the loop reacts to.
#[derive(Debug, Clone)]
pub enum Input {
    /// A key press.
    Key(KeyEvent),
    /// A frame from the link.
    Frame(Box<Inbound>),
    /// A frame signing refused (counted in link quality only).
    Refused(Refused),
}

/// Apply `inputs` at `now`, tick the core, and draw if `redraw`. Returns whether to go on.
pub fn step<B: Backend>(
    terminal: &mut Terminal<B>,
    app: &mut App,
    gcs: &mut Gcs,
    inputs: Vec<Input>,
    now: f64,
    redraw: bool,
) -> Result<Control, B::Error> {
    let mut control = Control::Continue;
    for input in inputs {
        match input {
            Input::Key(k) => {
                if app.on_key(k, gcs, now) == Control::Quit {
                    control = Control::Quit;
                }
            }
            Input::Frame(r) => link::deliver(gcs, &r, now),
            Input::Refused(r) => link::refused(gcs, &r),
        }
    }
    gcs.tick(now);
    let events = gcs.take_events();
    app.on_events(&events, gcs);
    if redraw && control == Control::Continue {
        terminal.draw(|f| view::draw(f, app, gcs, now))?;
    }
    Ok(control)
}

/// Restores the terminal when dropped (normal exit and errors; ratatui's panic hook covers
/// panics).
#[derive(Debug)]
struct TerminalGuard;

impl Drop for TerminalGuard {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

/// Read keys on a thread (crossterm's reads block) and hand them to the loop; the thread
/// ends within one poll interval of the loop going away.
fn spawn_key_reader() -> mpsc::Receiver<KeyEvent> {
    let (tx, rx) = mpsc::channel(64);
    std::thread::spawn(move || {
        while !tx.is_closed() {
            match event::poll(Duration::from_millis(100)) {
                Ok(true) => match event::read() {
                    Ok(event::Event::Key(k)) if k.kind != KeyEventKind::Release => {
                        if tx.blocking_send(k).is_err() {
                            break;
                        }
                    }
                    Ok(_) => {}
                    Err(_) => break,
                },
                Ok(false) => {}
                Err(_) => break,
            }
        }
    });
    rx
}

/// Seconds between screen redraws.
const REDRAW: Duration = Duration::from_millis(100);
/// Longest wait for a datagram before ticking again.
const POLL: Duration = Duration::from_millis(20);

/// The live view on `opts`' link until the user quits. `watchdog` is asked every pass and
/// ends the view with an error when it returns one (the demo checks its vehicle with it).
pub fn interactive(
    opts: &LinkOpts,
    mut watchdog: impl FnMut() -> Option<String>,
    on_open: impl FnOnce(&Link) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async {
        let cfg = opts.config();
        let mut link = link::open(
            opts.endpoints(),
            cfg.system_id,
            cfg.component_id,
            opts.key()?,
            None,
        )
        .await?;
        on_open(&link)?;
        // SIGTERM and SIGHUP (a closed terminal or tmux session) end the view like `q`, so
        // the terminal is restored and the demo's vehicle stopped.
        let hangup = Arc::new(AtomicBool::new(false));
        for kind in [SignalKind::terminate(), SignalKind::hangup()] {
            let mut sig = signal(kind)?;
            let flag = hangup.clone();
            tokio::spawn(async move {
                if sig.recv().await.is_some() {
                    flag.store(true, Ordering::SeqCst);
                }
            });
        }
        let mut terminal = ratatui::try_init()?;
        let _guard = TerminalGuard;
        let mut keys = spawn_key_reader();
        let start = Instant::now();
        let mut gcs = Gcs::new(cfg, 0.0);
        let mut app = App::default();
        let mut last_draw = Instant::now() - REDRAW;
        loop {
            if let Some(why) = watchdog() {
                anyhow::bail!(why);
            }
            if hangup.load(Ordering::SeqCst) {
                return Ok(());
            }
            let mut inputs: Vec<Input> = link
                .recv_within(POLL)
                .await
                .into_iter()
                .map(|r| Input::Frame(Box::new(r)))
                .collect();
            inputs.extend(link.take_refused().into_iter().map(Input::Refused));
            while let Ok(k) = keys.try_recv() {
                inputs.push(Input::Key(k));
            }
            let redraw = last_draw.elapsed() >= REDRAW;
            if redraw {
                last_draw = Instant::now();
            }
            let now = start.elapsed().as_secs_f64();
            let control = step(&mut terminal, &mut app, &mut gcs, inputs, now, redraw)?;
            link::send_all(&mut link, gcs.take_outgoing()).await;
            if control == Control::Quit {
                return Ok(());
            }
        }
    })
}
