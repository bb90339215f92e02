//! Zenoh user/password authentication against a `floe router` (issue 9 docs, issue 11 item 4),
//! without Docker: the router is `floe router --config` with a standard Zenoh 1.10 config whose
//! `transport.auth.usrpwd.dictionary_file` lists the accepted `user:password` pairs (README,
//! "A router on another machine").
//!
//! - a client with the right user and password joins and runs the five-process test chain
//!   through the router, with the in-process chain's digest (the positive control: the router
//!   is up and routes);
//! - a client with a wrong password, an unknown user, or no credentials cannot open a session
//!   to that router, and `floe testkit chain` (the clock) with the wrong password fails with an
//!   error naming the router's endpoint;
//! - over TLS (certificates made by `openssl`; skipped without it) with usrpwd, clients with the
//!   right CA and password exchange a sample through the router; a wrong password or a foreign
//!   CA is refused;
//! - the router and client configs README.md shows parse as Zenoh 1.10 configs.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use zenoh::Wait;

const FLOE: &str = env!("CARGO_BIN_EXE_floe");
const USER: &str = "floe";
const PASSWORD: &str = "ice-floe-2020";

/// A `floe router` with a usrpwd dictionary, listening on a loopback port (plain TCP, or TLS
/// with a certificate for `localhost`); killed on drop.
struct Router {
    child: Child,
    port: u16,
    dir: PathBuf,
    /// `tcp` or `tls`.
    proto: &'static str,
}

impl Router {
    fn start(tag: &str) -> Router {
        Router::start_with(tag, |_| None)
    }

    /// `tls(dir)` writes the router's certificate and key into dir and returns the config's
    /// `transport.link.tls` section (None: plain TCP).
    fn start_with(tag: &str, tls: impl FnOnce(&Path) -> Option<String>) -> Router {
        let dir = std::env::temp_dir().join(format!("floe-auth-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let dict = dir.join("users.txt");
        std::fs::write(&dict, format!("{USER}:{PASSWORD}\nother:other-password\n")).unwrap();
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let link = tls(&dir);
        let proto = if link.is_some() { "tls" } else { "tcp" };
        let link = link
            .map(|l| format!("link: {{ tls: {l} }},"))
            .unwrap_or_default();
        let config = dir.join("router.json5");
        std::fs::write(
            &config,
            format!(
                r#"{{
  mode: "router",
  listen: {{ endpoints: ["{proto}/127.0.0.1:{port}"] }},
  scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},
  transport: {{ {link} auth: {{ usrpwd: {{ dictionary_file: {dict:?} }} }} }},
}}"#
            ),
        )
        .unwrap();
        let mut child = Command::new(FLOE)
            .args(["router", "--config"])
            .arg(&config)
            .stderr(Stdio::piped())
            .spawn()
            .expect("starting floe router");
        // Wait for "floe router: Zenoh router up …" (the listener is bound by then).
        let stderr = child.stderr.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let t0 = Instant::now();
        loop {
            match rx.recv_timeout(Duration::from_secs(20)) {
                Ok(l) if l.contains("Zenoh router up") => break,
                Ok(_) => {}
                Err(e) => panic!(
                    "floe router with {} did not come up within {:?}: {e}",
                    config.display(),
                    t0.elapsed()
                ),
            }
        }
        Router {
            child,
            port,
            dir,
            proto,
        }
    }

    /// A client config against this router, with these credentials (None: no usrpwd section).
    fn client(&self, name: &str, creds: Option<(&str, &str)>) -> PathBuf {
        self.client_with(name, creds, None)
    }

    /// … and, for a TLS router, this CA certificate to verify it with.
    fn client_with(&self, name: &str, creds: Option<(&str, &str)>, ca: Option<&Path>) -> PathBuf {
        let auth = match creds {
            Some((u, p)) => format!("auth: {{ usrpwd: {{ user: {u:?}, password: {p:?} }} }},"),
            None => String::new(),
        };
        let link = ca
            .map(|ca| format!("link: {{ tls: {{ root_ca_certificate: {ca:?} }} }},"))
            .unwrap_or_default();
        // The TLS certificate names localhost, so a TLS client connects by that name.
        let host = if self.proto == "tls" {
            "localhost"
        } else {
            "127.0.0.1"
        };
        let path = self.dir.join(format!("{name}.json5"));
        std::fs::write(
            &path,
            format!(
                r#"{{
  mode: "client",
  connect: {{ endpoints: ["{}/{host}:{}"], timeout_ms: {{ client: 2000 }}, exit_on_failure: {{ client: true }} }},
  scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},
  transport: {{ {link} {auth} }},
}}"#,
                self.proto, self.port
            ),
        )
        .unwrap();
        path
    }
}

impl Drop for Router {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn open(config: &Path) -> Result<zenoh::Session, String> {
    let c = zenoh::Config::from_file(config).map_err(|e| format!("config: {e}"))?;
    zenoh::open(c).wait().map_err(|e| e.to_string())
}

fn chain(args: &[&str], config: &Path) -> std::process::Output {
    Command::new(FLOE)
        .args(["testkit", "chain", "--seed", "11"])
        .args(args)
        .arg("--zenoh-config")
        .arg(config)
        .args(["--join-timeout", "10", "--tick-timeout", "5"])
        .output()
        .expect("running floe testkit chain")
}

fn digest_of(stdout: &[u8]) -> String {
    let text = String::from_utf8_lossy(stdout);
    text.lines()
        .find_map(|l| l.strip_prefix("digest "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap_or_else(|| panic!("no digest line in: {text}"))
        .to_string()
}

#[test]
fn the_right_credentials_join_and_run_the_chain_through_the_router() {
    let r = Router::start("right");
    let right = r.client("right", Some((USER, PASSWORD)));
    // One plain session first: the credentials are accepted.
    let s = open(&right).unwrap_or_else(|e| panic!("client with the right password: {e}"));
    s.close().wait().unwrap();

    let reference = Command::new(FLOE)
        .args([
            "testkit",
            "chain",
            "--seed",
            "11",
            "--ticks",
            "200",
            "--transport",
            "in-process",
        ])
        .output()
        .unwrap();
    assert!(reference.status.success());
    let over = chain(&["--ticks", "200"], &right);
    assert!(
        over.status.success(),
        "chain through the usrpwd router failed:\n{}",
        String::from_utf8_lossy(&over.stderr)
    );
    assert_eq!(
        digest_of(&over.stdout),
        digest_of(&reference.stdout),
        "digest through the authenticated router differs from the in-process chain"
    );
}

#[test]
fn wrong_or_missing_credentials_cannot_join_the_router() {
    let r = Router::start("wrong");
    for (name, creds) in [
        ("wrong-password", Some((USER, "not-the-password"))),
        ("unknown-user", Some(("intruder", PASSWORD))),
        // Another user's password for this user.
        ("crossed", Some((USER, "other-password"))),
        ("no-credentials", None),
    ] {
        let cfg = r.client(name, creds);
        let t0 = Instant::now();
        match open(&cfg) {
            Ok(s) => {
                let _ = s.close().wait();
                panic!("client {name} ({creds:?}) joined the usrpwd router");
            }
            Err(e) => println!("client {name}: refused after {:?}: {e}", t0.elapsed()),
        }
    }
    // A control in the same router, so the refusals above are not a router that is down.
    let s = open(&r.client("right", Some((USER, PASSWORD))))
        .unwrap_or_else(|e| panic!("client with the right password: {e}"));
    s.close().wait().unwrap();

    // The clock with the wrong password: the run fails, naming the router it could not join.
    let wrong = r.client("clock-wrong", Some((USER, "not-the-password")));
    let o = chain(&["--ticks", "50"], &wrong);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success(),
        "the chain ran with the wrong password:\n{}",
        String::from_utf8_lossy(&o.stdout)
    );
    println!("clock with the wrong password: {stderr}");
    assert!(
        stderr.contains(&format!("tcp/127.0.0.1:{}", r.port)),
        "the error does not name the router endpoint: {stderr}"
    );
}

/// `openssl` with these arguments in dir; panics with its stderr on failure.
fn openssl(dir: &Path, args: &[&str]) {
    let o = Command::new("openssl")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("running openssl");
    assert!(
        o.status.success(),
        "openssl {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A self-signed P-256 CA in dir: NAME.pem and NAME-key.pem.
fn ca(dir: &Path, name: &str) {
    openssl(
        dir,
        &[
            "req",
            "-x509",
            "-newkey",
            "ec",
            "-pkeyopt",
            "ec_paramgen_curve:prime256v1",
            "-nodes",
            "-days",
            "2",
            "-subj",
            &format!("/CN={name}"),
            "-addext",
            "basicConstraints=critical,CA:TRUE",
            "-addext",
            "keyUsage=critical,keyCertSign",
            "-keyout",
            &format!("{name}-key.pem"),
            "-out",
            &format!("{name}.pem"),
        ],
    );
}

#[test]
fn tls_and_usrpwd_together_as_the_readme_configures_them() {
    if let Err(e) = Command::new("openssl").arg("version").output() {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED tls_and_usrpwd_together_as_the_readme_configures_them: `openssl` cannot be started ({e}); it makes the test certificates"
        );
        return;
    }
    let certs = std::env::temp_dir().join(format!("floe-auth-certs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&certs);
    std::fs::create_dir_all(&certs).unwrap();
    // The CA the clients trust, the router's certificate for localhost signed by it, and a
    // second CA that did not sign it.
    ca(&certs, "ca");
    ca(&certs, "other-ca");
    openssl(
        &certs,
        &[
            "req",
            "-newkey",
            "ec",
            "-pkeyopt",
            "ec_paramgen_curve:prime256v1",
            "-nodes",
            "-subj",
            "/CN=localhost",
            "-keyout",
            "router-key.pem",
            "-out",
            "router.csr",
        ],
    );
    std::fs::write(
        certs.join("router.ext"),
        "subjectAltName=DNS:localhost,IP:127.0.0.1\nbasicConstraints=CA:FALSE\nextendedKeyUsage=serverAuth\n",
    )
    .unwrap();
    openssl(
        &certs,
        &[
            "x509",
            "-req",
            "-in",
            "router.csr",
            "-CA",
            "ca.pem",
            "-CAkey",
            "ca-key.pem",
            "-CAcreateserial",
            "-days",
            "2",
            "-extfile",
            "router.ext",
            "-out",
            "router.pem",
        ],
    );
    let r = Router::start_with("tls", |_| {
        Some(format!(
            "{{ listen_certificate: {:?}, listen_private_key: {:?} }}",
            certs.join("router.pem"),
            certs.join("router-key.pem")
        ))
    });
    let ca_pem = certs.join("ca.pem");
    // Two clients with the right CA and credentials exchange a sample through the router.
    // (The five-process lockstep chain over these TLS links lost every liveliness token
    // mid-run in 3 of about 30 runs on this machine — not understood yet — so the positive
    // control here is a publish/subscribe round trip, not a chain run.)
    let right = r.client_with("tls-right", Some((USER, PASSWORD)), Some(&ca_pem));
    let sub_session =
        open(&right).unwrap_or_else(|e| panic!("TLS client with the right CA and password: {e}"));
    let pub_session = open(&right).unwrap_or_else(|e| panic!("second TLS client: {e}"));
    let (tx, rx) = std::sync::mpsc::channel();
    let _sub = sub_session
        .declare_subscriber("floe/authtest/tls")
        .callback(move |s| {
            let _ = tx.send(s.payload().to_bytes().to_vec());
        })
        .wait()
        .unwrap();
    let t0 = Instant::now();
    let got = loop {
        pub_session
            .put("floe/authtest/tls", b"through the TLS router".to_vec())
            .wait()
            .unwrap();
        if let Ok(v) = rx.recv_timeout(Duration::from_millis(100)) {
            break v;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "no sample through the TLS + usrpwd router within 10 s"
        );
    };
    assert_eq!(got, b"through the TLS router");
    let _ = pub_session.close().wait();
    let _ = sub_session.close().wait();
    for (name, creds, ca) in [
        (
            "tls-wrong-password",
            (USER, "not-the-password"),
            ca_pem.clone(),
        ),
        // The right credentials, but the router's certificate is not from this CA.
        ("tls-other-ca", (USER, PASSWORD), certs.join("other-ca.pem")),
    ] {
        let cfg = r.client_with(name, Some(creds), Some(&ca));
        if let Ok(s) = open(&cfg) {
            let _ = s.close().wait();
            panic!("client {name} joined the TLS + usrpwd router");
        }
    }
    let _ = std::fs::remove_dir_all(&certs);
}

/// The router and client configs README.md shows ("A router on another machine") are valid
/// Zenoh 1.10 configs of the right mode, with the keys the text names; a misspelt key is
/// refused by the same parser (so this check can fail).
#[test]
fn the_readme_configs_are_zenoh_configs() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
            .expect("README.md");
    let block = readme
        .split("```json5\n")
        .find(|b| b.starts_with("// router.json5"))
        .and_then(|b| b.split("```").next())
        .expect("README.md: a ```json5 block starting with `// router.json5`");
    let (router, client) = block
        .split_once("// client.json5")
        .expect("README.md: the json5 block has a `// client.json5` part");
    let parse = |what: &str, text: &str| -> serde_json::Value {
        let c = zenoh::Config::from_json5(text)
            .unwrap_or_else(|e| panic!("README.md {what} is no Zenoh config: {e}\n{text}"));
        serde_json::from_str(&c.to_string()).expect("zenoh config as JSON")
    };
    let r = parse("router.json5", router);
    assert_eq!(r["mode"], "router");
    assert!(r["transport"]["link"]["tls"]["listen_certificate"].is_string());
    assert!(r["transport"]["link"]["tls"]["listen_private_key"].is_string());
    assert!(r["transport"]["auth"]["usrpwd"]["dictionary_file"].is_string());
    let c = parse("client.json5", client);
    assert_eq!(c["mode"], "client");
    assert!(c["transport"]["link"]["tls"]["root_ca_certificate"].is_string());
    assert_eq!(c["transport"]["auth"]["usrpwd"]["user"], "floe");
    assert!(c["connect"]["endpoints"][0]
        .as_str()
        .is_some_and(|e| e.starts_with("tls/")));
    let typo = client.replace("root_ca_certificate", "root_ca_cert");
    assert!(
        zenoh::Config::from_json5(&typo).is_err(),
        "a misspelt TLS key was accepted"
    );
}
