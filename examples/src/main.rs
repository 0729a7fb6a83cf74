fn main() {
    println!("tompc");
}
