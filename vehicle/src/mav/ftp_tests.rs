//! Unit tests of the FTP server (`super`): listing, open, read, burst read, terminate,
//! NAKs, stale and bounded sessions, and its routing through the dispatch.

use super::*;
use crate::link::PeerId;

const A: Owner = (1 as PeerId, 255, 190);
const B: Owner = (2 as PeerId, 255, 191);

fn server() -> (FtpServer, ParamStore) {
    let store = ParamStore::default();
    (FtpServer::new(&store), store)
}

fn req(op: Opcode, session: u8, offset: u32, data: &[u8]) -> FtpMessage {
    FtpMessage::request(10, session, op, offset, data.to_vec())
}

fn read_req(op: Opcode, session: u8, offset: u32, size: u8) -> FtpMessage {
    let mut r = req(op, session, offset, &[]);
    r.size = size;
    r
}

/// Open `path` in `session` as `who`; returns the announced size.
fn open(s: &mut FtpServer, p: &ParamStore, who: Owner, session: u8, path: &str) -> u32 {
    let r = s.handle(
        who,
        &req(Opcode::OpenFileRO, session, 0, path.as_bytes()),
        0.0,
        p,
    );
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].opcode, Opcode::Ack, "open {path}: {:?}", r[0]);
    assert_eq!((r[0].seq, r[0].session, r[0].size), (11, session, 4));
    u32::from_le_bytes([r[0].data[0], r[0].data[1], r[0].data[2], r[0].data[3]])
}

fn nak_of(r: &[FtpMessage]) -> Option<NakError> {
    assert_eq!(r.len(), 1);
    r[0].nak_error()
}

#[test]
fn root_and_metadata_directories_list_with_sizes_then_eof() {
    let (mut s, p) = server();
    let r = s.handle(A, &req(Opcode::ListDirectory, 0, 0, b"/"), 0.0, &p);
    assert_eq!(r[0].data, b"D@PARAM\0Dmetadata\0");
    let r = s.handle(A, &req(Opcode::ListDirectory, 0, 0, b"metadata"), 0.0, &p);
    let text = String::from_utf8(r[0].data.clone()).expect("ascii");
    assert!(text.starts_with("Fgeneral.json\t") && text.contains("\0Fparameters.json\t"));
    let r = s.handle(A, &req(Opcode::ListDirectory, 0, 2, b"metadata"), 0.0, &p);
    assert_eq!(nak_of(&r), Some(NakError::EndOfFile));
    let r = s.handle(A, &req(Opcode::ListDirectory, 0, 0, b"/nope"), 0.0, &p);
    assert_eq!(nak_of(&r), Some(NakError::FileNotFound));
}

#[test]
fn read_file_returns_the_file_and_eof_past_its_end() {
    let (mut s, p) = server();
    let size = open(&mut s, &p, A, 3, "@PARAM/param.pck");
    let expected = pck::param_pck(&p, false);
    assert_eq!(size as usize, expected.len());
    let mut got = Vec::new();
    for _ in 0..100 {
        let r = s.handle(
            A,
            &read_req(Opcode::ReadFile, 3, got.len() as u32, 100),
            0.0,
            &p,
        );
        assert_eq!(r.len(), 1);
        if r[0].nak_error() == Some(NakError::EndOfFile) {
            break;
        }
        assert_eq!(r[0].offset as usize, got.len());
        assert!(r[0].data.len() <= 100);
        got.extend_from_slice(&r[0].data);
    }
    assert_eq!(got, expected);
}

#[test]
fn burst_read_streams_numbered_chunks_and_marks_the_last() {
    let (mut s, p) = server();
    let size = open(&mut s, &p, A, 0, "/metadata/parameters.json") as usize;
    assert!(
        size > BURST_PACKETS * 80,
        "file of {size} bytes fits one burst"
    );
    let r = s.handle(A, &read_req(Opcode::BurstReadFile, 0, 0, 80), 0.0, &p);
    assert_eq!(r.len(), BURST_PACKETS);
    assert!(r.iter().all(|m| m.data.len() == 80));
    let seqs: Vec<u16> = r.iter().map(|m| m.seq).collect();
    assert_eq!(seqs, (11..11 + BURST_PACKETS as u16).collect::<Vec<_>>());
    assert!(r[..BURST_PACKETS - 1].iter().all(|m| !m.burst_complete));
    assert!(r[BURST_PACKETS - 1].burst_complete);
    assert_eq!(r[5].offset, 400);
    // A burst reaching the end stops there, short last chunk marked complete.
    let near_end = (size - 100) as u32;
    let r = s.handle(
        A,
        &read_req(Opcode::BurstReadFile, 0, near_end, 80),
        0.0,
        &p,
    );
    assert_eq!(r.iter().map(|m| m.data.len()).collect::<Vec<_>>(), [80, 20]);
    assert!(r[1].burst_complete);
    let r = s.handle(
        A,
        &read_req(Opcode::BurstReadFile, 0, size as u32, 80),
        0.0,
        &p,
    );
    assert_eq!(nak_of(&r), Some(NakError::EndOfFile));
    let mut whole = Vec::new();
    let mut at = 0;
    for _ in 0..100 {
        let r = s.handle(A, &read_req(Opcode::BurstReadFile, 0, at, 0), 0.0, &p);
        if r[0].opcode == Opcode::Nak {
            break;
        }
        for m in &r {
            whole.extend_from_slice(&m.data);
        }
        at = whole.len() as u32;
    }
    assert_eq!(whole, &s.parameters[..]);
}

#[test]
fn terminate_closes_only_that_session() {
    let (mut s, p) = server();
    open(&mut s, &p, A, 1, "metadata/general.json");
    open(&mut s, &p, B, 1, "metadata/general.json");
    let r = s.handle(A, &req(Opcode::TerminateSession, 1, 0, &[]), 0.0, &p);
    assert_eq!(r[0].opcode, Opcode::Ack);
    let r = s.handle(A, &read_req(Opcode::ReadFile, 1, 0, 10), 0.0, &p);
    assert_eq!(nak_of(&r), Some(NakError::InvalidSession));
    let r = s.handle(B, &read_req(Opcode::ReadFile, 1, 0, 10), 0.0, &p);
    assert_eq!(
        r[0].opcode,
        Opcode::Ack,
        "the other client's session was closed"
    );
    let r = s.handle(A, &req(Opcode::TerminateSession, 1, 0, &[]), 0.0, &p);
    assert_eq!(nak_of(&r), Some(NakError::InvalidSession));
}

#[test]
fn sessions_are_bounded_and_stale_ones_make_room() {
    let (mut s, p) = server();
    for id in 0..MAX_SESSIONS as u8 {
        open(&mut s, &p, A, id, "metadata/general.json");
    }
    let r = s.handle(
        B,
        &req(Opcode::OpenFileRO, 9, 0, b"metadata/general.json"),
        1.0,
        &p,
    );
    assert_eq!(nak_of(&r), Some(NakError::NoSessionsAvailable));
    // Reading keeps session 0 fresh; the other three go stale.
    let r = s.handle(
        A,
        &read_req(Opcode::ReadFile, 0, 0, 10),
        STALE_AFTER - 1.0,
        &p,
    );
    assert_eq!(r[0].opcode, Opcode::Ack);
    let later = STALE_AFTER + 2.0;
    let r = s.handle(
        B,
        &req(Opcode::OpenFileRO, 9, 0, b"metadata/general.json"),
        later,
        &p,
    );
    assert_eq!(r[0].opcode, Opcode::Ack);
    assert_eq!(s.open_sessions(), 2);
    let r = s.handle(A, &read_req(Opcode::ReadFile, 1, 0, 10), later, &p);
    assert_eq!(
        nak_of(&r),
        Some(NakError::InvalidSession),
        "stale session served"
    );
}

#[test]
fn reset_closes_the_askers_sessions_only() {
    let (mut s, p) = server();
    open(&mut s, &p, A, 1, "metadata/general.json");
    open(&mut s, &p, A, 2, "metadata/general.json");
    open(&mut s, &p, B, 1, "metadata/general.json");
    let r = s.handle(A, &req(Opcode::ResetSessions, 0, 0, &[]), 0.0, &p);
    assert_eq!(r[0].opcode, Opcode::Ack);
    assert_eq!(s.open_sessions(), 1);
}

#[test]
fn writes_and_unknown_opcodes_are_refused_per_spec() {
    let (mut s, p) = server();
    for op in [
        Opcode::CreateFile,
        Opcode::WriteFile,
        Opcode::RemoveFile,
        Opcode::CreateDirectory,
        Opcode::RemoveDirectory,
        Opcode::OpenFileWO,
        Opcode::TruncateFile,
        Opcode::Rename,
    ] {
        let r = s.handle(A, &req(op, 0, 0, b"@PARAM/param.pck"), 0.0, &p);
        assert_eq!(nak_of(&r), Some(NakError::FileProtected), "{op:?}");
        assert_eq!(r[0].req_opcode, op);
    }
    for op in [
        Opcode::ListDirectoryWithTime,
        Opcode::Unknown(77),
        Opcode::Ack,
    ] {
        let r = s.handle(A, &req(op, 0, 0, b"/"), 0.0, &p);
        assert_eq!(nak_of(&r), Some(NakError::UnknownCommand), "{op:?}");
    }
    let r = s.handle(A, &req(Opcode::OpenFileRO, 0, 0, b"/etc/passwd"), 0.0, &p);
    assert_eq!(nak_of(&r), Some(NakError::FileNotFound));
    let r = s.handle(A, &req(Opcode::OpenFileRO, 0, 0, b"metadata"), 0.0, &p);
    assert_eq!(nak_of(&r), Some(NakError::Fail));
    let r = s.handle(A, &req(Opcode::OpenFileRO, 0, 0, &[0xff, 0xfe]), 0.0, &p);
    assert_eq!(nak_of(&r), Some(NakError::FileNotFound));
    assert_eq!(s.open_sessions(), 0);
}

#[test]
fn crc_of_a_file_matches_the_one_announced() {
    let (mut s, p) = server();
    let r = s.handle(
        A,
        &req(Opcode::CalcFileCRC32, 0, 0, b"metadata/general.json"),
        0.0,
        &p,
    );
    assert_eq!(r[0].data, s.general_metadata().0.to_le_bytes());
    let (_, uri) = s.general_metadata();
    assert_eq!(uri, "mftp://metadata/general.json");
}

#[test]
fn param_pck_snapshot_is_taken_at_open() {
    let (mut s, mut p) = server();
    open(&mut s, &p, A, 0, "@PARAM/param.pck?withdefaults=1");
    let before = pck::param_pck(&p, true);
    let i = p.index_of("FS_GCS_TIMEOUT").expect("exists");
    p.set(i, 42.0).expect("accepted");
    let r = s.handle(A, &read_req(Opcode::ReadFile, 0, 0, 239), 0.0, &p);
    assert_eq!(r[0].data, before[..before.len().min(MAX_DATA)]);
    assert_eq!(&r[0].data[..2], &[0x1c, 0x67]);
}
fn ftp_frame(target_system: u8, req: &FtpMessage) -> crate::link::Inbound {
    let ftp = FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system,
        target_component: 1,
        payload: req.encode(),
    };
    let message = MavMessage::FILE_TRANSFER_PROTOCOL(ftp);
    crate::link::Inbound::from_ground_station(7, crate::link::InboundMessage::Known(message))
}

#[test]
fn dispatch_answers_ftp_to_its_sender_only_and_ignores_others_traffic() {
    use super::super::{Identity, ProtocolMachine, Snapshot};
    use crate::link::Destination;
    use heli_protocol::Outbound;
    let id = Identity {
        system_id: 1,
        component_id: 1,
        unix_epoch_us: 0,
    };
    let mut v = ProtocolMachine::new(id, ParamStore::default(), 0.0);
    let snap = Snapshot::default();
    let open = req(Opcode::OpenFileRO, 2, 0, b"@PARAM/param.pck");
    assert!(
        v.handle(&ftp_frame(9, &open), 0.0, &snap).is_empty(),
        "not ours"
    );
    let out = v.handle(&ftp_frame(1, &open), 0.0, &snap);
    assert_eq!(out.len(), 1);
    let (Destination::Peer(7), Outbound::Message(MavMessage::FILE_TRANSFER_PROTOCOL(f))) = &out[0]
    else {
        panic!("{out:?}")
    };
    assert_eq!((f.target_system, f.target_component), (255, 190));
    let reply = FtpMessage::decode(&f.payload).expect("decodes");
    assert_eq!((reply.opcode, reply.session), (Opcode::Ack, 2));
    // A size field beyond the data area is NAKed InvalidDataSize.
    let mut bad = ftp_frame(1, &read_req(Opcode::ReadFile, 2, 0, 10));
    if let crate::link::InboundMessage::Known(MavMessage::FILE_TRANSFER_PROTOCOL(f)) =
        &mut bad.message
    {
        f.payload[4] = 250;
    }
    let out = v.handle(&bad, 0.1, &snap);
    let Some((_, Outbound::Message(MavMessage::FILE_TRANSFER_PROTOCOL(f)))) = out.first() else {
        panic!("{out:?}")
    };
    let nak = FtpMessage::decode(&f.payload).expect("decodes");
    assert_eq!(nak.nak_error(), Some(NakError::InvalidDataSize));
}

proptest::proptest! {
    #[test]
    fn any_request_sequence_is_answered_within_bounds(
        reqs in proptest::collection::vec(
            (0u8..=20, 0u8..6, 0u32..40_000, 0u8..=239, 0usize..5, 0u8..3), 1..60)
    ) {
        let (mut s, p) = server();
        let paths = ["@PARAM/param.pck", "metadata/parameters.json", "/", "nope", ""];
        for (i, (op, session, offset, size, path, who)) in reqs.into_iter().enumerate() {
            let owner = (u64::from(who), 255, 190);
            let mut r = req(Opcode::from_u8(op), session, offset, paths[path].as_bytes());
            if matches!(r.opcode, Opcode::ReadFile | Opcode::BurstReadFile) {
                r.size = size;
            }
            let out = s.handle(owner, &r, i as f64 * 0.5, &p);
            proptest::prop_assert!(!out.is_empty() && out.len() <= BURST_PACKETS);
            // One reply per request with seq + 1; a burst's packets numbered on from there.
            let numbered = |(k, m): (usize, &FtpMessage)| {
                m.seq == r.seq.wrapping_add(1).wrapping_add(k as u16)
                    && m.req_opcode == r.opcode
                    && m.data.len() <= MAX_DATA
            };
            proptest::prop_assert!(out.iter().enumerate().all(numbered));
            proptest::prop_assert!(s.open_sessions() <= MAX_SESSIONS);
        }
    }
}
