//! The README's code stays compiled: its "A robot in a swarm" block is the code of
//! `examples/robot.rs` (built by `cargo test` and checked by clippy), verbatim.

#[test]
fn the_readme_shows_the_robot_example_verbatim() {
    let readme = include_str!("../README.md");
    let example = include_str!("../examples/robot.rs");
    let between = |text: &'static str, open: &str, close: &str| {
        let start = text.find(open).expect("opening marker") + open.len();
        let len = text[start..].find(close).expect("closing marker");
        &text[start..start + len]
    };
    let shown = between(readme, "```rust,ignore\n", "```\n");
    let code = between(
        example,
        "// README example: begin\n",
        "// README example: end\n",
    );
    assert_eq!(
        shown, code,
        "copy examples/robot.rs's example into README.md"
    );
}

#[test]
fn the_workspace_readme_excerpt_is_code_of_the_example() {
    let readme = include_str!("../../README.md");
    let example = include_str!("../examples/robot.rs");
    let start = readme.find("```rust,ignore\n").expect("the excerpt") + "```rust,ignore\n".len();
    let excerpt = &readme[start..start + readme[start..].find("```\n").expect("its end")];
    for line in excerpt.lines() {
        let code = line
            .split(" // ")
            .next()
            .expect("split yields one part")
            .trim();
        if code.is_empty() || code.starts_with("//") {
            continue;
        }
        assert!(
            example.lines().any(|l| l.trim_start().starts_with(code)),
            "README.md's excerpt line is not in examples/robot.rs: {line}"
        );
    }
}
