fn main() {
    println!("hclbf");
}
