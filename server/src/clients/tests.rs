//! The registry's rules: who may command, leases, rate limits.

use super::*;

fn socket(clients: &Clients, port: u16) -> Who {
    let addr: SocketAddr = format!("127.0.0.1:{port}").parse().expect("addr");
    Who::Socket {
        id: clients.connect(addr, 60.0),
        addr,
    }
}

#[test]
fn one_operator_at_a_time() {
    let c = Clients::default();
    let (alice, bob) = (socket(&c, 1), socket(&c, 2));
    assert_eq!(
        c.permit(&bob, false),
        Ok(()),
        "nobody holds control: anyone may command"
    );
    c.claim(&alice, Some("alice")).expect("claim");
    assert_eq!(c.operator().as_deref(), Some("alice"));
    assert_eq!(c.permit(&alice, false), Ok(()));
    assert_eq!(
        c.permit(&bob, false),
        Err(Refusal::Held {
            holder: "alice".into()
        })
    );
    assert_eq!(
        c.permit(&bob, true),
        Ok(()),
        "the e-stop, from this machine"
    );
    assert_eq!(
        c.claim(&bob, None),
        Err(Refusal::Held {
            holder: "alice".into()
        })
    );
    assert_eq!(c.release(&bob), Err(Refusal::NotHolder));
    c.release(&alice).expect("release");
    assert_eq!(c.permit(&bob, false), Ok(()));
    let Who::Socket { id, .. } = alice else {
        unreachable!()
    };
    c.claim(&alice, None).expect("claim again");
    assert!(c.disconnect(id), "disconnecting releases");
    assert_eq!(c.operator(), None);
}

#[test]
fn http_clients_hold_control_by_lease() {
    let c = Clients::default();
    let addr: SocketAddr = "10.0.0.5:4000".parse().expect("addr");
    let anonymous = Who::Http { addr, lease: None };
    let lease = c
        .claim(&anonymous, Some("script"))
        .expect("claim")
        .expect("lease");
    let holder = Who::Http {
        addr,
        lease: Some(lease),
    };
    assert_eq!(c.permit(&holder, false), Ok(()));
    assert!(matches!(
        c.permit(&anonymous, false),
        Err(Refusal::Held { .. })
    ));
    assert!(
        matches!(c.permit(&anonymous, true), Err(Refusal::Held { .. })),
        "not on this machine"
    );
}

#[test]
fn a_lease_is_never_shown_and_a_client_goes_by_its_name() {
    let c = Clients::default();
    let addr: SocketAddr = "10.0.0.5:4000".parse().expect("addr");
    let anonymous = Who::Http { addr, lease: None };
    assert_eq!(c.label(&anonymous), "http client (10.0.0.5:4000)");
    let lease = c
        .claim(&anonymous, Some("bench script"))
        .expect("claim")
        .expect("lease");
    let secret = lease.reveal().to_owned();
    assert_eq!(secret.len(), 32);
    let holder = Who::Http {
        addr,
        lease: Some(lease),
    };
    assert_eq!(c.label(&holder), "bench script", "the operator's name");
    assert_eq!(c.label(&anonymous), "http client (10.0.0.5:4000)");
    for shown in [
        format!("{holder:?}"),
        holder.to_string(),
        c.label(&holder),
        format!("{:?}", c.lock().operator),
    ] {
        assert!(!shown.contains(&secret), "{shown}");
    }
    let socket = socket(&c, 7);
    assert!(
        c.label(&socket).starts_with("client "),
        "{}",
        c.label(&socket)
    );
    c.claim(&socket, Some("alice"))
        .expect_err("held by the script");
}

#[test]
fn commands_are_rate_limited() {
    let c = Clients::default();
    let who = socket(&c, 3);
    let allowed = (0..1000).filter(|_| c.permit(&who, false).is_ok()).count();
    assert!(
        (100..=110).contains(&allowed),
        "a burst of about {COMMAND_BURST}: {allowed}"
    );
}
