fn main() {
    println!("pathlight");
}
